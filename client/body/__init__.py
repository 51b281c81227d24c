"""The avatar's full body (SPEC §6): anthropometric skeleton, kinematics, IK.

Public API: ``BodyConfig``, ``Body`` (``.skeleton``, ``.solve(BodyTargets) ->
BodyPose``), ``BodyTargets``, ``BodyPose``.
"""

from footfall.client.body.body import Body, BodyConfig, BodyPose, BodyTargets

__all__ = ["Body", "BodyConfig", "BodyPose", "BodyTargets"]
