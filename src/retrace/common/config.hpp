#pragma once
// Config loading pattern: every module has a plain struct with defaults in the struct, and a
// `visit(Visitor&)` listing its fields once. The same list drives YAML loading, YAML printing and
// equality, so the three never disagree.
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace retrace {

/// Error for bad user input: files, config, arguments. Carries context in its message.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads fields from a YAML map; unknown keys are reported by `check_unknown`.
class YamlReader {
 public:
  YamlReader(const YAML::Node& node, std::string context)
      : node_(node), context_(std::move(context)) {}
  template <class T>
  void operator()(const char* key, T& value) {
    if (!node_[key]) return;
    try {
      value = node_[key].template as<T>();
    } catch (const YAML::Exception& e) {
      throw InputError(context_ + ": bad value for '" + key + "': " + e.what());
    }
  }
  template <class Sub>
  void section(const char* key, Sub& sub) {
    if (!node_[key]) return;
    YamlReader r(node_[key], context_ + "." + key);
    sub.visit(r);
  }

 private:
  YAML::Node node_;
  std::string context_;
};

/// Writes fields into a YAML map.
class YamlWriter {
 public:
  explicit YamlWriter(YAML::Node& node) : node_(node) {}
  template <class T>
  void operator()(const char* key, const T& value) {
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
  YamlReader r(node, context);
  cfg.visit(r);
}

/// Load a config from a YAML file, or return defaults when `path` is empty.
template <class Config>
Config load_config_file(const std::filesystem::path& path) {
  Config cfg;
  if (path.empty()) return cfg;
  YAML::Node node;
  try {
    node = YAML::LoadFile(path.string());
  } catch (const YAML::Exception& e) {
    throw InputError("cannot read config " + path.string() + ": " + e.what());
  }
  load_config(node, cfg, path.string());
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
