"""Type aliases shared by the forms."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import ufl

# a material or geometric parameter: a float, or a dolfinx Constant (changed without recompiling)
type Scalar = float | ufl.core.expr.Expr
# a function of UFL expressions or floats, such as U(J, 1/kappa)
type ScalarFunction = Callable[..., Any]
