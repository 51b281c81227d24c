"""The multi-avatar viewer: every operator's avatar of a scene, drawn with moderngl.

Modules, from pure to GL to processes:

- ``camera``: orbit camera math, projection to pixels, framing (numpy only).
- ``geometry``: quaternions, segment end points as instances, meshes, user colours.
- ``overlays``: ground markings (support polygon, ZMP, CoM, footprints, plan),
  label anchors and HUD lines as plain arrays and strings.
- ``text``: strings rasterized once with Pillow into a shared atlas.
- ``synthetic``: walking stick-figure scenes for tests and the benchmark.
- ``renderer``: the GL programs and per-frame draws into any framebuffer.
- ``sources``: scenes from a live server, a scene recording or a result.
- ``headless``: EGL context, offscreen target, PNG / MP4 / snapshot output.
- ``controls`` and ``window``: the interactive window (moderngl-window).
- ``cli`` and ``bench``: ``footfall viewer`` and ``footfall bench viewer``.
"""
