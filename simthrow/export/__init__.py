"""Throw trajectories for real controllers: the stream at a controller rate (:mod:`.stream`) and the
files a robot takes it from (:mod:`.files`: JSON, CSV, ROS 2 YAML, NPZ). This stage sits between
the trajectory and the simulator: it never sees MuJoCo."""
