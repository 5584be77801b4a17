"""The 3D low-order panel method: surface mesh, influence coefficients, solver, loads."""
