"""The quadrotor leader, by concern (this module only gathers their names for older imports).

* :mod:`quadrotor_model`: the model (6)-(9), its parameters, RK4;
* :mod:`quadrotor_pid`: the cascaded PID of Fig. 10, (47)-(48), its gains;
* :mod:`leader`: the leaders (quadrotor, virtual), Remark 6.2's feedback, :func:`leader.build_leader`;
* :mod:`leader_spec`: the scenario's ``leader`` section (:class:`leader_spec.LeaderSpec`), validated at load.
"""
from __future__ import annotations

from .kinematic import wrap_angle
from .leader import (FormationFeedback, Leader, LeaderState, QuadrotorLeader, VirtualLeader, build_leader,
                     leader_from_config, position_correction, remark_6_2_feedback, world_error)
from .quadrotor_model import QuadrotorParams, rk4_step, rotor_speed_mix, state_derivative, thrust_direction
from .quadrotor_pid import PID_AXES, Pid, PidGains, QuadrotorGains

__all__ = ["FormationFeedback", "Leader", "LeaderState", "QuadrotorLeader", "VirtualLeader", "build_leader",
           "leader_from_config", "position_correction", "remark_6_2_feedback", "world_error", "QuadrotorParams",
           "rk4_step", "rotor_speed_mix", "state_derivative", "thrust_direction", "PID_AXES", "Pid", "PidGains",
           "QuadrotorGains", "wrap_angle"]
