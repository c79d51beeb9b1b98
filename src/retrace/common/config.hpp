#pragma once
// Config loading pattern: every module has a plain struct with defaults in the struct, and a
// `visit(Visitor&)` listing its fields once. The same list drives YAML loading (where keys it does
// not list are errors), YAML printing and equality, so they never disagree. An optional
// `validate(const ConfigCheck&)` checks ranges whenever the struct is loaded. Reading and
// writing YAML is the config layer's (retrace/config/yaml.hpp): algorithms never see yaml-cpp.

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

/// The shortest decimal text that reads back as exactly `v` (0.15, not 0.14999999999999999);
/// YAML's .inf / .nan spellings for the rest.
std::string shortest_decimal(double v);

}  // namespace retrace
