#pragma once
// A sweep over every numeric value of a config struct: each one set alone to values no range
// admits must be refused on loading, with a message naming its key.
#include "retrace/common/config.hpp"
#include "retrace/config/yaml.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

namespace retrace::test {

/// Paths ("planner.max_accel") of the numeric leaves of a config's YAML form.
inline void numeric_leaves(const YAML::Node& n, const std::string& prefix,
                           std::vector<std::string>& out) {
  for (const auto& kv : n) {
    const std::string key = prefix + kv.first.as<std::string>();
    double number = 0;
    if (kv.second.IsMap())
      numeric_leaves(kv.second, key + ".", out);
    else if (kv.second.IsScalar() && YAML::convert<double>::decode(kv.second, number))
      out.push_back(key);
  }
}

/// "a: {b: {c: VALUE}}" for the path "a.b.c".
inline std::string yaml_at(const std::string& path, const std::string& value) {
  std::string open, close;
  size_t start = 0;
  for (size_t dot; (dot = path.find('.', start)) != std::string::npos; start = dot + 1)
    open += path.substr(start, dot - start) + ": {", close += "}";
  return open + path.substr(start) + ": " + value + close;
}

/// The InputError message of loading `key: value` into a default `Config` (a test failure when
/// it loads or throws something else).
template <class Config>
std::string config_refusal(const std::string& key, const std::string& value) {
  const std::string yaml = yaml_at(key, value);
  try {
    Config cfg;
    load_config(YAML::Load(yaml), cfg, "c.yaml");
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << yaml << ": not an InputError: " << e.what();
    return {};
  }
  ADD_FAILURE() << yaml << ": accepted";
  return {};
}

/// Every numeric value of `Config` (but `unchecked`) refuses NaN and -1e300 (real numbers) or
/// INT_MIN (integers, which refuse NaN as a type error already) naming the key.
template <class Config>
void expect_every_number_range_checked(const std::set<std::string>& unchecked) {
  std::vector<std::string> keys;
  numeric_leaves(to_yaml(Config{}), "", keys);
  ASSERT_GT(keys.size(), 10u);
  for (const auto& key : keys) {
    if (unchecked.count(key)) continue;
    std::vector<std::string> msgs{config_refusal<Config>(key, ".nan")};
    if (msgs[0].find("bad value") != std::string::npos)
      msgs = {config_refusal<Config>(key, "-2147483648")};
    else
      msgs.push_back(config_refusal<Config>(key, "-1e300"));
    for (const auto& msg : msgs) {
      EXPECT_NE(msg.find("'" + key + "'"), std::string::npos) << key << " -> " << msg;
      EXPECT_NE(msg.find(" must "), std::string::npos) << key << " -> " << msg;
    }
  }
}

}  // namespace retrace::test
