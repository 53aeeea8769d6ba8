"""MuJoCo physics check (extra ``sim``): MJCF, playback, balance controller, figures."""
