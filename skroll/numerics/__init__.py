"""The numerics: tensors, the rubber law, contact and friction, the mesh, assembly, linear solvers and the march.

Nothing here reads a scene: every function takes arrays and the frozen records of ``skroll.model``.
"""
