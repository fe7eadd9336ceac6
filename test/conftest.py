"""Shared test setup: keep DDS traffic of this test run private to it."""

import os
import random

# Each run gets its own DDS domain on localhost so that a concurrent demo or test run is not heard.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
