#pragma once
// The config layer: config structs (common/config.hpp) read from and written to YAML, and YAML
// files parsed with their size, duplicate keys and alias expansion checked. The only layer that
// knows yaml-cpp; the algorithms' headers never include it.
#include "retrace/common/config.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/features/descriptor_type.hpp"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

/// Descriptor types in YAML configs are spelled "brief" and "orb".
template <>
struct YAML::convert<retrace::DescriptorType> {
  static Node encode(retrace::DescriptorType t) { return Node(retrace::descriptor_name(t)); }
  static bool decode(const Node& node, retrace::DescriptorType& t) {
    if (!node.IsScalar()) return false;
    const auto parsed = retrace::parse_descriptor_type(node.Scalar());
    if (!parsed)
      throw RepresentationException(node.Mark(),
                                    "expected brief or orb, not '" + node.Scalar() + "'");
    t = *parsed;
    return true;
  }
};

namespace retrace {

/// Parses YAML text: a syntax error, a duplicate key in any map (both lines named) or a document
/// that expands (aliases included) to more than `max_nodes` nodes is an InputError naming
/// `context` and the line.
YAML::Node parse_yaml(const std::string& text, const std::string& context,
                      size_t max_nodes = kMaxYamlNodes);
/// read_text_file + parse_yaml.
YAML::Node load_yaml_file(const std::filesystem::path& file, const std::string& what,
                          size_t max_bytes = kMaxConfigBytes);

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
