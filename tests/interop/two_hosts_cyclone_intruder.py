#!/usr/bin/env python3
"""A Cyclone DDS peer on the laptop host without DDS Security credentials (a stock ROS 2
laptop with no keystore): for DURATION seconds it reads rt/gait/state with
`ros2 topic echo`'s QoS and publishes GaitCommand(2.5 Hz, balance-spine) on
rt/gait/command with `ros2 topic pub`'s QoS at 5 Hz. Prints one line
`received=N published=M matched_readers=K` (K: the most readers its writer matched).
Run by two_hosts_cyclone_intruder.sh."""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cyclone_interop import (  # noqa: E402  (the hand-written IDL types and QoS)
    BALANCE_SPINE,
    ROS2_TOPIC_PUB_QOS,
    ROS_DEFAULT_QOS,
    GaitCommand_,
    GaitState_,
)
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

if os.environ.get("NETNS_RUN_INSIDE") != "1":
    print("two_hosts_cyclone_intruder.py: run inside launch-scripts/netns-run", file=sys.stderr)
    sys.exit(2)
domain, seconds = int(sys.argv[1]), float(sys.argv[2])
dp = DomainParticipant(domain)
reader = DataReader(dp, Topic(dp, "rt/gait/state", GaitState_), qos=ROS_DEFAULT_QOS)
writer = DataWriter(dp, Topic(dp, "rt/gait/command", GaitCommand_), qos=ROS2_TOPIC_PUB_QOS)
command = GaitCommand_(stride_frequency=2.5, controller=BALANCE_SPINE, spine_amplitude=0.3)
received = published = matched = 0
end = time.time() + seconds
next_pub = time.time()
while time.time() < end:
    received += len(reader.take(N=100))
    if time.time() >= next_pub:
        writer.write(command)
        published += 1
        next_pub += 0.2
    matched = max(matched, len(writer.get_matched_subscriptions()))
    time.sleep(0.01)
print(f"received={received} published={published} matched_readers={matched}", flush=True)
