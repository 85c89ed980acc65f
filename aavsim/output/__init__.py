"""What a person sees of an episode: the Rerun recorder (and its MuJoCo bridge), offscreen video,
and the paper's plots. Observers only: an episode runs the same with or without them.

Submodules are imported on demand (``rerun`` and ``mujoco`` are heavy): :mod:`~aavsim.output.recorder`,
:mod:`~aavsim.output.mjrerun`, :mod:`~aavsim.output.video`, :mod:`~aavsim.output.plots`; what they draw of a
grid terrain (meshes, the wet area, heights on the water) is :mod:`~aavsim.output.terrainview`.
"""
