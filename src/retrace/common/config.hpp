#pragma once
// Config loading pattern: every module has a plain struct with defaults in the struct, and a
// `visit(Visitor&)` listing its fields once. The same list drives YAML loading (where keys it does
// not list are errors), YAML printing and equality, so they never disagree. An optional
// `validate(const ConfigCheck&)` checks ranges whenever the struct is loaded.
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace retrace {

/// Error for bad user input: files, config, arguments. Carries context in its message.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The known key closest to `key` (edit distance), or empty when none is close enough to be a typo.
std::string closest_key(const std::string& key, const std::vector<std::string>& known);

/// Range checks of a config struct's fields; errors name the file or section and the key.
/// A struct opts in with `void validate(const ConfigCheck&) const`, run whenever it is loaded.
class ConfigCheck {
 public:
  /// `context`: the file (or what the values came from); `prefix`: the section path, "a.b.".
  explicit ConfigCheck(std::string context, std::string prefix = {})
      : context_(std::move(context)), prefix_(std::move(prefix)) {}
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;
  void finite(const char* key, double v) const;
  void positive(const char* key, double v) const;                        ///< finite and > 0
  void non_negative(const char* key, double v) const;                    ///< finite and >= 0
  void in_range(const char* key, double v, double lo, double hi) const;  ///< finite, lo <= v <= hi
  /// `low` must be below `high` (both finite).
  void less(const char* low_key, double low, const char* high_key, double high) const;
  void one_of(const char* key, const std::string& v, const std::vector<std::string>& allowed) const;
  const std::string& context() const { return context_; }
  /// `key` with the section path, as messages name it ("planner.grid_resolution").
  std::string name(const std::string& key) const { return prefix_ + key; }

 private:
  std::string context_, prefix_;
};

/// Whether a config struct has `validate(const ConfigCheck&)` (a trait rather than a
/// requires-expression: this header is also compiled as C++17 by the ROS node).
template <class C, class = void>
struct has_validate : std::false_type {};
template <class C>
struct has_validate<
    C, std::void_t<decltype(std::declval<const C&>().validate(std::declval<const ConfigCheck&>()))>>
    : std::true_type {};

/// Runs the struct's `validate` when it has one.
template <class Config>
void validate_config(const Config& cfg, const std::string& context,
                     const std::string& prefix = {}) {
  if constexpr (has_validate<Config>::value) cfg.validate(ConfigCheck(context, prefix));
}

template <class Config>
void validate_tree(const Config& cfg, const std::string& context, const std::string& prefix = {});

/// Visits the sections of a struct for validate_tree (fields are the struct's own validate's).
class SectionValidator {
 public:
  SectionValidator(const std::string& context, const std::string& prefix)
      : context_(context), prefix_(prefix) {}
  template <class T>
  void operator()(const char*, T&) {}
  template <class Sub>
  void section(const char* key, Sub& sub) {
    validate_tree(sub, context_, prefix_ + key + ".");
  }

 private:
  const std::string& context_;
  const std::string& prefix_;
};

/// Validates every section of `cfg` (depth first), then `cfg` itself: the check of a config built
/// in code, which YAML loading does section by section as it reads.
template <class Config>
void validate_tree(const Config& cfg, const std::string& context, const std::string& prefix) {
  SectionValidator v(context, prefix);
  const_cast<Config&>(cfg).visit(v);  // the visitor only reads
  validate_config(cfg, context, prefix);
}

/// Lists the keys a struct's `visit` names (fields and sections).
class KeyLister {
 public:
  template <class T>
  void operator()(const char* key, T&) {
    keys.emplace_back(key);
  }
  template <class Sub>
  void section(const char* key, Sub&) {
    keys.emplace_back(key);
  }
  std::vector<std::string> keys;
};

/// What a YAML value of type T must be, for messages.
template <class T>
std::string expected_type() {
  if constexpr (std::is_same_v<T, bool>)
    return "true or false";
  else if constexpr (std::is_integral_v<T> && std::is_unsigned_v<T>)
    return "a whole number >= 0";
  else if constexpr (std::is_integral_v<T>)
    return "a whole number";
  else if constexpr (std::is_floating_point_v<T>)
    return "a number";
  else if constexpr (std::is_same_v<T, std::string>)
    return "a string";
  else
    return "a value of another type";
}

/// Reads fields from a YAML map. Keys the struct does not list are errors (with the closest known
/// key suggested), so that a typo never passes silently; each struct is validated once read.
class YamlReader {
 public:
  /// `prefix`: path of the section being read ("" or "teach.frontend.").
  YamlReader(const YAML::Node& node, std::string context, std::string prefix = {});
  template <class T>
  void operator()(const char* key, T& value) {
    if (!is_map()) return;
    const YAML::Node child = std::as_const(node_)[key];
    if (!child) return;
    try {
      value = child.template as<T>();
    } catch (const YAML::Exception& e) {
      throw InputError(
          context_ + (e.mark.is_null() ? "" : " line " + std::to_string(e.mark.line + 1)) +
          ": bad value for '" + prefix_ + key + "': it must be " + expected_type<T>() + ", not " +
          (child.IsScalar()     ? "'" + child.Scalar() + "'"
           : child.IsSequence() ? std::string("a list")
                                : std::string("a map")));
    }
  }
  template <class Sub>
  void section(const char* key, Sub& sub) {
    if (!is_map()) return;
    const YAML::Node child = std::as_const(node_)[key];
    if (!child) return;
    read(child, sub, context_, prefix_ + key + ".");
  }
  /// Reads `cfg` from `node`: unknown keys first, then the values, then `cfg.validate`.
  template <class Config>
  static void read(const YAML::Node& node, Config& cfg, const std::string& context,
                   const std::string& prefix = {}) {
    YamlReader r(node, context, prefix);
    KeyLister lister;
    Config copy = cfg;
    copy.visit(lister);
    r.check_unknown(lister.keys);
    cfg.visit(r);
    validate_config(cfg, context, prefix);
  }
  /// Throws InputError for a key of the map that is not in `known`.
  void check_unknown(const std::vector<std::string>& known) const;

 private:
  bool is_map() const { return node_ && node_.IsMap(); }
  YAML::Node node_;
  std::string context_, prefix_;
};

/// The shortest decimal text that reads back as exactly `v` (0.15, not 0.14999999999999999);
/// YAML's .inf / .nan spellings for the rest.
std::string shortest_decimal(double v);

/// Writes fields into a YAML map.
class YamlWriter {
 public:
  explicit YamlWriter(YAML::Node& node) : node_(node) {}
  template <class T>
  void operator()(const char* key, const T& value) {
    if constexpr (std::is_floating_point_v<T>)
      node_[key] = shortest_decimal(static_cast<double>(value));
    else
      node_[key] = value;
  }
  template <class Sub>
  void section(const char* key, const Sub& sub) {
    YAML::Node child;
    YamlWriter w(child);
    const_cast<Sub&>(sub).visit(w);
    node_[key] = child;
  }

 private:
  YAML::Node& node_;
};

/// Load `cfg` fields present in `node` (missing ones keep their defaults).
template <class Config>
void load_config(const YAML::Node& node, Config& cfg, const std::string& context = "config") {
  YamlReader::read(node, cfg, context);
}

/// A config file's YAML: at most 1 MiB, no duplicate keys, a bounded node count with aliases
/// expanded (load_yaml_file in common/input_file.hpp); errors name the file and line.
YAML::Node load_config_yaml(const std::filesystem::path& path);

/// Load a config from a YAML file, or return defaults when `path` is empty.
template <class Config>
Config load_config_file(const std::filesystem::path& path) {
  Config cfg;
  if (path.empty()) return cfg;
  load_config(load_config_yaml(path), cfg, path.string());
  return cfg;
}

template <class Config>
YAML::Node to_yaml(const Config& cfg) {
  YAML::Node node;
  YamlWriter w(node);
  const_cast<Config&>(cfg).visit(w);
  return node;
}

template <class Config>
std::string to_yaml_string(const Config& cfg) {
  YAML::Emitter out;
  out << to_yaml(cfg);
  return out.c_str();
}

}  // namespace retrace
