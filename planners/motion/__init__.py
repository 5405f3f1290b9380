"""Motion planning (paper appendix A8, low-level action): SQP trajectory optimization for the
bimanual iiwa7 arms, IK-based suction pick-and-place for the UR5, dense verification.

Entry points::

    from station.layout import planning_scene          # or build a PlanningScene yourself
    from planners.motion.planner import planner_for
    from planners.motion.state import MotionState
    planner = planner_for("bimanual", planning_scene("bimanual"))
    result = planner.plan(Action(("apple",), "left bin"), MotionState(q, object_poses, object_sizes))

``MotionState.q`` maps robot names (``iiwa_left``, ``iiwa_right``, ``ur5``) to joint vectors
(7 for an iiwa, 6 for the UR5; a missing robot is at its home); ``object_poses`` maps names
to the object's centre (xyz or a RigidTransform); ``object_sizes`` to full extents (m).

Trajectory format (``PlanResult.trajectories``): a list of :class:`results.Phase`. Each phase has ``name`` (approach, descend, lift, transfer, place or settle
before a drop, retreat),
``robot`` (the model instance whose ``{robot}.position`` port it drives), ``trajectory`` (a
Drake Trajectory of that robot's joint positions, plant joint order, time from 0 to
``end_time()``, zero velocity at both ends, retimed time-optimally by Toppra within the
joints' velocity/acceleration limits, straight moves near the table also within an
end-effector speed limit) and
``gripper`` (bool held during the phase: iiwa grasp closed, or ``suction.command`` on for the
UR5), and ``start`` (s from the plan's start). A robot's phase starts where its previous
one ended; in a two-arm plan (two objects, no arm named: each arm takes one; or an object
handed from arm to arm) both arms' phases run at once. Switch the gripper between phases. Hand-over and pick-up plans end
holding the object (last phase gripper True).

Every object of ``MotionState`` is an obstacle (a box of its extent at its pose); the moved
object only from the descent on, when it is attached to the tool. Places on a surface or
beside an object are the nearest free spot (two objects sent there are not stacked).

``PlanResult.success`` is False with ``reason`` in ``unreachable`` (no arm reaches object and
target), ``ik_infeasible``, ``not_converged``, ``verification_failed``, ``blocked`` (objects
leave no collision-free grasp or place pose); bad requests (unknown object/target, wrong
joint vector size, non-finite pose) raise ``InputError``/``ValueError``.
"""
