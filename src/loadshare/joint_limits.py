"""The joint position-limit speed cap, one formula for the IK and the command limiter.

Within ``margin`` m of a joint's position limit the speed toward that limit is at most

    joint_speed · clip(d / m, 0, 1),      d the distance to the limit [rad],

falling linearly from the full speed at the margin's edge to zero at the limit (with m = 0: the
full speed short of the limit, zero at or beyond it). Beyond the margin the joint speed limit
alone applies. The IK (:mod:`loadshare.ik`) holds a joint at this cap and re-solves the others;
the limiter (:mod:`loadshare.safety.limits`) enforces it on the command, so a solution of the IK
passes the limiter unscaled.

The IK used ``joint_speed · d / (m − d)`` until issue 15: full speed already at d = m/2, so between
m/2 and m the IK asked for speeds the limiter then cut, with its one factor for every joint, and
the grasp left its path; near the limit the two agree to first order
(``tests/test_limits.py::test_the_ik_and_the_limiter_agree_on_the_speed_toward_a_near_limit``).

The formula is compiled (numba, :mod:`loadshare._joint_limits_kernels`), so that the compiled IK
and limiter call it; :func:`speed_fraction_toward_limit` is that function.
"""

from __future__ import annotations

from loadshare._joint_limits_kernels import speed_fraction_toward_limit

__all__ = ["speed_fraction_toward_limit"]
