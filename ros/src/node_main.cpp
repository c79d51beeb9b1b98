// retrace_node: teach and repeat on a ROS 1 robot (README "On a robot").
#include "convert.hpp"
#include "node.hpp"
#include "retrace/common/log.hpp"
#include "retrace/config/yaml.hpp"

#include <ros/xmlrpc_manager.h>
#include <spdlog/sinks/base_sink.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <mutex>

namespace {

// Every way the node can be told to go: SIGINT (Ctrl-C, roslaunch), SIGTERM, SIGHUP (the
// terminal or SSH session closed), SIGQUIT, and the master's shutdown request (rosnode kill, a
// new node of the same name). All of them only set a flag; the main thread stops the robot before
// anything goes away. Left to their default action, they would end the process with the last
// non-zero command standing on the base.
constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT};
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
void on_signal(int sig) {
  g_signal = sig;
  g_stop = true;
}
const char* signal_name(int sig) {
  switch (sig) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    case SIGHUP:
      return "SIGHUP";
    case SIGQUIT:
      return "SIGQUIT";
  }
  return "a signal";
}

// An exception that escapes a thread (or one thrown where none may be) ends the process through
// std::terminate: the node, while it exists, gets one last zero out first, best effort.
std::atomic<retrace::ros1::RetraceNode*> g_node{nullptr};
[[noreturn]] void on_terminate() {
  const char* what = "no exception";
  std::string text;
  if (const std::exception_ptr e = std::current_exception()) {
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      text = x.what();
      what = text.c_str();
    } catch (...) {
      what = "an exception of unknown type";
    }
  }
  // stderr, not rosconsole: its locks may be held by the failing thread.
  std::fprintf(stderr, "retrace_node: terminate (%s): sending a zero cmd_vel\n", what);
  if (auto* node = g_node.load()) node->emergency_stop();
  std::abort();
}
std::mutex g_shutdown_mutex;
std::string g_shutdown_reason;

void on_shutdown_request(XmlRpc::XmlRpcValue& params, XmlRpc::XmlRpcValue& result) {
  {
    std::lock_guard lock(g_shutdown_mutex);
    g_shutdown_reason = "shutdown requested";
    if (params.getType() == XmlRpc::XmlRpcValue::TypeArray && params.size() > 1 &&
        params[1].getType() == XmlRpc::XmlRpcValue::TypeString)
      g_shutdown_reason += ": " + static_cast<std::string>(params[1]);
  }
  g_stop = true;
  result = ros::xmlrpc::responseInt(1, "", 0);
}

/// The library's log lines go to rosconsole (so /rosout and set_logger_level see them), under
/// the logger name ros.retrace.library.
class RosconsoleSink : public spdlog::sinks::base_sink<std::mutex> {
 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    const std::string text(msg.payload.data(), msg.payload.size());
    switch (msg.level) {
      case spdlog::level::trace:
      case spdlog::level::debug:
        ROS_DEBUG_NAMED("retrace.library", "%s", text.c_str());
        break;
      case spdlog::level::info:
        ROS_INFO_NAMED("retrace.library", "%s", text.c_str());
        break;
      case spdlog::level::warn:
        ROS_WARN_NAMED("retrace.library", "%s", text.c_str());
        break;
      case spdlog::level::err:
        ROS_ERROR_NAMED("retrace.library", "%s", text.c_str());
        break;
      default:
        ROS_FATAL_NAMED("retrace.library", "%s", text.c_str());
        break;
    }
  }
  void flush_() override {}
};

}  // namespace

int main(int argc, char** argv) {
  std::set_terminate(on_terminate);
  ros::init(argc, argv, "retrace_node", ros::init_options::NoSigintHandler);
  for (int sig : kStopSignals) {
    // Started under nohup, the hang-up is ignored on purpose: an SSH session dropping must not
    // end a node the operator detached from it.
    if (sig == SIGHUP && std::signal(SIGHUP, SIG_IGN) == SIG_IGN) continue;
    std::signal(sig, on_signal);
  }
  // rosconsole filters by its own levels; the library hands it everything from debug up.
  auto logger = std::make_shared<spdlog::logger>("retrace", std::make_shared<RosconsoleSink>());
  logger->set_level(spdlog::level::debug);
  retrace::set_logger(logger);

  ros::NodeHandle nh, pnh("~");
  // The master's shutdown request would otherwise shut roscpp down on its own thread, taking
  // the publishers with it before the robot got its zero command.
  ros::XMLRPCManager::instance()->unbind("shutdown");
  ros::XMLRPCManager::instance()->bind("shutdown", on_shutdown_request);

  std::unique_ptr<retrace::ros1::Engine> engine;
  try {
    XmlRpc::XmlRpcValue params;
    YAML::Node tree(YAML::NodeType::Map);
    if (ros::param::get(ros::this_node::getName(), params)) tree = retrace::ros1::to_yaml(params);
    engine = std::make_unique<retrace::ros1::Engine>(tree, ros::this_node::getName() + "/");
  } catch (const std::exception& e) {
    ROS_FATAL("%s", e.what());
    return 2;
  }
  ROS_INFO("%s", engine->vocabulary_info().c_str());
  ROS_INFO("map_path %s", engine->resolve(engine->settings().map_path).c_str());
  ROS_INFO("config (private parameters, same keys as --config YAML):\n%s",
           engine->config_yaml().c_str());

  ros::CallbackQueue processing;
  int status = 0;
  std::string why = "shutting down";
  {
    retrace::ros1::RetraceNode node(nh, pnh, processing, *engine);
    g_node = &node;
    // Images and services on their own thread; odometry, scans and the watchdog on two others,
    // so that a slow frame never holds back a safety stop.
    ros::AsyncSpinner image_spinner(1, &processing);
    ros::AsyncSpinner safety_spinner(2);
    image_spinner.start();
    safety_spinner.start();
    ROS_INFO("ready: services %s/{teach,repeat}/{start,stop}, %s/repeat/pause",
             pnh.getNamespace().c_str(), pnh.getNamespace().c_str());
    try {
      while (ros::ok() && !g_stop) ros::WallDuration(0.005).sleep();
    } catch (const std::exception& e) {
      why = std::string("failed: ") + e.what();
      status = 1;
    }
    if (g_signal) why = signal_name(g_signal);
    {
      std::lock_guard lock(g_shutdown_mutex);
      if (!g_shutdown_reason.empty()) why = g_shutdown_reason;
    }
    node.shutdown(why);              // image processing stops, then zero several times
    ros::WallDuration(0.2).sleep();  // let the zero commands go out on the wire
    safety_spinner.stop();
    image_spinner.stop();
    g_node = nullptr;
  }
  ros::shutdown();
  return status;
}
