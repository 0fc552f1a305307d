"""The MyoHand layer every hand task builds on, one job per module.

The hand and every task env:

* :mod:`.hand_spec` -- myo-sim's MyoHand as an editable ``MjSpec``, with MyoSuite's legacy hand
  physics restored as options (:class:`~.hand_spec.HandOptions`);
* :mod:`.hand_env` -- the run-wide config and ``BatchedEnv`` skeleton of all hand tasks;
* :mod:`.muscles` -- the muscle state the ``proprio`` observation starts with;
* :mod:`.draws` -- an episode's uniform draws scaled to the task's ranges;
* :mod:`.refit` -- what the compiler derives, rewritten after a per-env edit of a compiled model
  (a resized body's BVH, a body's new mass).

The object-free tasks (``hand_pose``, ``hand_reach``):

* :mod:`.free_hand_scene` -- their scene: the hand and its fingertip target sites;
* :mod:`.free_hand_env` -- their env machinery (:class:`~.free_hand_env.FreeHandEnv`).

The object tasks (``reorient``, ``pen``):

* :mod:`.rotations` -- MyoSuite's Euler convention, quaternions, slerp;
* :mod:`.object_scene` -- the object's six joints, contact defaults and placement with the hand;
* :mod:`.object_frame` -- the object's world pose in closed form from its joints;
* :mod:`.clearance` -- object-hand distances, and lifting an RSI start clear of the hand;
* :mod:`.object_env` -- their env machinery (:class:`~.object_env.ObjectTaskEnv`);
* :mod:`.object_curricula` -- their SDS and range-only curricula.
"""
