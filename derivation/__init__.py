"""Symbolic derivation of the turbine plant (the single source of truth for ``generated/``).

SymPy builds, from frames and forces, the 7-DOF equations of motion of the turbine (6-DOF hull +
rotor spin about body x) with gravity/buoyancy (two variable-fill tanks), the rotor, hull drag by
strip theory and the mooring cable, keeping every parameter symbolic. :mod:`.model` assembles the
pieces; :mod:`.codegen` prints CasADi and C code for them into ``generated/``. Only
``mcttool regen`` writes there.

Modules: :mod:`.symbols` (the symbol vectors), :mod:`.frames` (rotations, kinematics),
:mod:`.rigid_body` (Newton-Euler from momenta), :mod:`.hydrostatics`, :mod:`.rotor`, :mod:`.drag`,
:mod:`.cable`, :mod:`.model`, :mod:`.codegen`.
"""
