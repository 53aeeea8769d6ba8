"""Run files: one module per file format, each with its schema (keys, shapes, units), one
dataclass, one atomic writer, one reader raising :class:`~centauro_gait.exceptions.RunFileError`
and a ``format_version`` stored in the file.

- :mod:`.trajectory`: ``trajectory.npz`` (the executed walk), :class:`ExecutedTrajectory`,
  :func:`write_trajectory`, :func:`read_trajectory`.
- :mod:`.summary`: ``summary.json`` (parameters, QP size, scenario, figures),
  :class:`RunSummary`, :func:`write_summary`, :func:`read_summary`, :func:`read_params`.
- :mod:`.joints`: ``joints.npz`` (+ ``joints.csv`` on request) (the IK's joint trajectory),
  :class:`JointTrajectory`, :func:`write_joints`, :func:`read_joints`.
- :mod:`.sim`: ``sim.npz`` (the physics check).
- :mod:`.storage`: the atomic write and the checked .npz read they share.

This package imports nothing above it in the data flow (scenario → planning → walk → runs →
wholebody → physics → cli) but :mod:`centauro_gait.planning.params`.
"""
