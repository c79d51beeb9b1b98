#!/usr/bin/python3
"""Stops a ROS node the way the master does, for the shutdown tests: `kill` sends the master's
shutdown request (as `rosnode kill`), `replace` registers a new node under the same name (the
master then shuts the old one down). Prints "signal WALL_S" just before acting, after the
imports, so that the time measured is the request's, not Python's start-up.

Usage: stop_node.py kill|replace NODE_NAME
"""
import sys
import time

import rosnode
import rospy


def main():
    mode, name = sys.argv[1], sys.argv[2]
    if mode == "kill":
        print("signal %.6f" % time.time(), flush=True)
        rosnode.kill_nodes([name])
    else:
        print("signal %.6f" % time.time(), flush=True)
        rospy.init_node(name.lstrip("/"), disable_signals=True)
        time.sleep(2.5)


if __name__ == "__main__":
    main()
