#include "retrace/config/yaml.hpp"

#include <yaml-cpp/eventhandler.h>

#include <algorithm>
#include <map>
#include <sstream>
#include <vector>

namespace retrace {
namespace fs = std::filesystem;

namespace {

/// Walks the parser's events before the document is built: duplicate keys, aliases to a node
/// still open (a cycle), nesting depth, and the node count with aliases expanded.
class YamlChecker : public YAML::EventHandler {
 public:
  YamlChecker(const std::string& context, size_t max_nodes)
      : context_(context), max_nodes_(max_nodes) {}

  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t a) override { leaf(m, a, 1, nullptr); }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t a) override {
    if (a >= anchor_size_.size() || anchor_size_[a] == 0)
      fail(m, "an alias refers to the node that holds it (a cycle)");
    leaf(m, 0, anchor_size_[a], nullptr);
  }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t a,
                const std::string& value) override {
    leaf(m, a, 1, &value);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t a,
                       YAML::EmitterStyle::value) override {
    open(m, a, false);
  }
  void OnSequenceEnd() override { close(); }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t a,
                  YAML::EmitterStyle::value) override {
    open(m, a, true);
  }
  void OnMapEnd() override { close(); }

 private:
  struct Frame {
    bool map = false;
    YAML::anchor_t anchor = 0;
    size_t size = 1;
    bool expect_key = true;
    std::map<std::string, int> keys;  ///< key -> line (1-based)
  };

  [[noreturn]] void fail(const YAML::Mark& m, const std::string& what) const {
    throw InputError(context_ + " line " + std::to_string(m.line + 1) + ": " + what);
  }
  void count(const YAML::Mark& m, size_t n) {
    total_ += n;
    if (total_ > max_nodes_)
      fail(m, "the document holds more than " + std::to_string(max_nodes_) +
                  " values (aliases expanded); this file is far larger than any it should be");
  }
  void anchor(YAML::anchor_t a, size_t size) {
    if (a == 0) return;
    if (a >= anchor_size_.size()) anchor_size_.resize(a + 1, 0);
    anchor_size_[a] = size;
  }
  /// A node complete in its parent: its size added, and a map's key checked for a duplicate.
  void add_to_parent(const YAML::Mark& m, size_t size, const std::string* scalar) {
    if (stack_.empty()) return;
    Frame& f = stack_.back();
    f.size += size;
    if (!f.map) return;
    if (f.expect_key && scalar) {
      const auto [it, inserted] = f.keys.emplace(*scalar, m.line + 1);
      if (!inserted)
        fail(m, "duplicate key '" + *scalar + "' (first given on line " +
                    std::to_string(it->second) + ")");
    }
    f.expect_key = !f.expect_key;
  }
  void leaf(const YAML::Mark& m, YAML::anchor_t a, size_t size, const std::string* scalar) {
    count(m, size);
    anchor(a, size);
    add_to_parent(m, size, scalar);
  }
  void open(const YAML::Mark& m, YAML::anchor_t a, bool map) {
    count(m, 1);
    if (stack_.size() >= 200) fail(m, "values nested deeper than 200 levels");
    if (a != 0 && a >= anchor_size_.size()) anchor_size_.resize(a + 1, 0);
    Frame f;
    f.map = map;
    f.anchor = a;
    stack_.push_back(std::move(f));
    marks_.push_back(m);
  }
  void close() {
    const Frame f = std::move(stack_.back());
    const YAML::Mark m = marks_.back();
    stack_.pop_back();
    marks_.pop_back();
    anchor(f.anchor, f.size);
    add_to_parent(m, f.size, nullptr);
  }

  const std::string& context_;
  size_t max_nodes_;
  size_t total_ = 0;
  std::vector<Frame> stack_;
  std::vector<YAML::Mark> marks_;
  std::vector<size_t> anchor_size_;  ///< anchor -> expanded size; 0 while open
};

[[noreturn]] void yaml_error(const std::string& context, const YAML::Exception& e) {
  if (e.mark.is_null()) throw InputError(context + ": not valid YAML: " + e.msg);
  throw InputError(context + " line " + std::to_string(e.mark.line + 1) + ", column " +
                   std::to_string(e.mark.column + 1) + ": not valid YAML: " + e.msg);
}

}  // namespace

YAML::Node parse_yaml(const std::string& text, const std::string& context, size_t max_nodes) {
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    YamlChecker checker(context, max_nodes);
    parser.HandleNextDocument(checker);
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    yaml_error(context, e);
  }
}

YAML::Node load_yaml_file(const fs::path& file, const std::string& what, size_t max_bytes) {
  return parse_yaml(read_text_file(file, what, max_bytes), what + " " + file.string());
}

YAML::Node load_config_yaml(const fs::path& path) {
  return parse_yaml(read_text_file(path, "config", kMaxConfigBytes), path.string());
}

YamlReader::YamlReader(const YAML::Node& node, std::string context, std::string prefix)
    : node_(node), context_(std::move(context)), prefix_(std::move(prefix)) {
  if (node_ && !node_.IsNull() && !node_.IsMap())
    throw InputError(context_ + ": " + (prefix_.empty() ? "the file" : "'" + prefix_ + "'") +
                     " must be a map of keys and values");
}

void YamlReader::check_unknown(const std::vector<std::string>& known) const {
  if (!is_map()) return;
  for (const auto& kv : node_) {
    if (!kv.first.IsScalar()) throw InputError(context_ + ": keys must be plain names");
    const auto key = kv.first.as<std::string>();
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    const std::string hint = closest_key(key, known);
    throw InputError(context_ + ": unknown key '" + prefix_ + key + "'" +
                     (hint.empty() ? "" : " (did you mean '" + prefix_ + hint + "'?)"));
  }
}

}  // namespace retrace
