"""Off-screen video of any run: a compact trace written by a hook, rendered later.

* :mod:`marsbullet.video.trace` — :class:`~marsbullet.video.trace.TraceWriter` (an episode hook)
  and :func:`~marsbullet.video.trace.load_trace`.
* :mod:`marsbullet.video.top` — the 2-D map view (OpenCV/numpy).
* :mod:`marsbullet.video.scene3d` — a PyBullet replay scene (DIRECT, tiny renderer).
* :mod:`marsbullet.video.render` — frames -> H.264 MP4 (``marsbullet render``).
"""
