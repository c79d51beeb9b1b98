#!/usr/bin/env python3
"""An independent listener for the ROS safety tests: every cmd_vel with its wall arrival time,
and every /rosout line of retrace_node, one per line (flushed), until killed.

Usage: cmd_listener.py OUT_FILE
Lines: "cmd WALL_S V W" and "rosout WALL_S LEVEL NODE MESSAGE".
"""
import sys
import time

import rospy
from geometry_msgs.msg import Twist
from rosgraph_msgs.msg import Log


def main():
    out = open(sys.argv[1], "w", buffering=1)
    rospy.init_node("cmd_listener", anonymous=True, disable_signals=False)

    def on_cmd(msg):
        out.write("cmd %.6f %.6f %.6f\n" % (time.time(), msg.linear.x, msg.angular.z))

    def on_log(msg):
        if "retrace" in msg.name:
            text = msg.msg.replace("\n", " ")
            out.write("rosout %.6f %d %s %s\n" % (time.time(), msg.level, msg.name, text))

    rospy.Subscriber("cmd_vel", Twist, on_cmd, queue_size=1000, tcp_nodelay=True)
    rospy.Subscriber("/rosout", Log, on_log, queue_size=1000)
    out.write("ready %.6f\n" % time.time())
    rospy.spin()


if __name__ == "__main__":
    main()
