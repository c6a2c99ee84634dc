"""UFL weak forms for axisymmetric large-deformation aspiration, one module per ingredient.

Pure UFL plus the dolfinx objects it is handed: no configs, files or CLI here. Every quantity is
nondimensional (lengths by the pipette radius Rp, stresses by the shear modulus G) and every
integrand carries the axisymmetric weight R (the factor 2*pi is dropped throughout).
"""

from forms import _ufl_order  # noqa: F401  (numeric Constant order: stable form signatures)
