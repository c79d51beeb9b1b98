// retrace_node: teach and repeat on a ROS 1 robot (README "On a robot").
#include "convert.hpp"
#include "node.hpp"
#include "retrace/common/log.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>

#include <atomic>
#include <csignal>
#include <filesystem>

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

}  // namespace

int main(int argc, char** argv) {
  // Our own SIGINT handler: the robot must get a zero command before the node goes away.
  ros::init(argc, argv, "retrace_node", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  auto logger = spdlog::stderr_color_mt("retrace");
  logger->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  logger->set_level(spdlog::level::info);
  retrace::set_logger(logger);

  ros::NodeHandle nh, pnh("~");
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
  ROS_INFO("config (private parameters, same keys as --config YAML):\n%s",
           engine->config_yaml().c_str());

  ros::CallbackQueue processing;
  retrace::ros1::RetraceNode node(nh, pnh, processing, *engine);
  // Images and services on their own thread; odometry, scans and the watchdog on two others, so
  // that a slow frame never holds back a safety stop.
  ros::AsyncSpinner image_spinner(1, &processing);
  ros::AsyncSpinner safety_spinner(2);
  image_spinner.start();
  safety_spinner.start();
  ROS_INFO("ready: services %s/{teach,repeat}/{start,stop}, %s/repeat/pause",
           pnh.getNamespace().c_str(), pnh.getNamespace().c_str());
  while (ros::ok() && !g_stop) ros::WallDuration(0.05).sleep();
  node.stop_robot("shutting down");
  ros::WallDuration(0.2).sleep();  // let the zero command go out
  safety_spinner.stop();
  image_spinner.stop();
  ros::shutdown();
  return 0;
}
