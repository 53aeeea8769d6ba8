"""Interactive 3-D viewer of a walk (extra ``[viewer]``: meshcat, with the ``[robot]`` model).

``centauro-gait view DIR`` serves a live MeshCat viewer of the walk in ``DIR``;
``centauro-gait view DIR --html FILE`` writes it as one self-contained HTML file.

- :mod:`.animation`: what is shown, read from the run files (frames at ``fps``, markers);
- :mod:`.scene`: the MeshCat scene (robot meshes, CoM, ZMP, footholds, support polygons);
- :mod:`.export`: the self-contained HTML;
- :mod:`.command`: the ``view`` command (``add_parser``, ``run``).

Nothing here imports meshcat or pinocchio until a scene is drawn.
"""
