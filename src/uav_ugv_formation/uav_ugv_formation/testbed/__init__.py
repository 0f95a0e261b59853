"""Test beds of the project that need no ROS: network namespaces for runs across hosts (:mod:`.netns`)."""
