"""Every figure of a run, drawn from its files (the bottom of the data flow).

- :mod:`.walk`: ``plane.png`` and ``velocity.png`` of ``trajectory.npz`` + ``summary.json``;
- :mod:`.robot`: ``walk.gif`` and ``snapshots.png`` of ``joints.npz`` (stick figure);
- :mod:`.sim`: ``sim_com_zmp.png`` and ``sim.gif`` of ``sim.npz``.

matplotlib (Agg backend) is imported by the modules, not here.
"""
