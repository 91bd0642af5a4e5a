#!/usr/bin/env python3
"""A Cyclone DDS reader on the laptop host (what `ros2 topic echo /gait/state` is on a
stock ROS 2 install) counts rt/gait/state from the robot host for DURATION seconds and
prints one line `SECOND:COUNT ...` (wall-clock seconds). Run by two_hosts_cyclone.sh."""
import collections
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cyclone_interop import GaitState_  # noqa: E402  (the hand-written IDL types)
from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

if os.environ.get("NETNS_RUN_INSIDE") != "1":
    print("two_hosts_cyclone.py: run inside launch-scripts/netns-run (via two_hosts_cyclone.sh)", file=sys.stderr)
    sys.exit(2)
domain, seconds = int(sys.argv[1]), float(sys.argv[2])
dp = DomainParticipant(domain)
topic = Topic(dp, "rt/gait/state", GaitState_)
reader = DataReader(dp, topic, qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)),
                                       Policy.History.KeepLast(10)))
counts = collections.Counter()
end = time.time() + seconds
while time.time() < end:
    for _ in reader.take(N=100):
        counts[int(time.time())] += 1
    time.sleep(0.01)
print(" ".join(f"{k}:{v}" for k, v in sorted(counts.items())), flush=True)
