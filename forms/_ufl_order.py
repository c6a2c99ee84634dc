"""Make UFL's canonical operand order independent of how many Constants exist.

UFL sorts the operands of sums and products with `ufl.sorting.cmp_expr`, which compares Constants
by their repr, "Constant(domain, shape, count)", as strings: counts 19 and 2 compare as "19" < "2".
Rebuilding a problem later in a process (the next scene of a sweep, a fit evaluation) shifts the
global count across a digit boundary, reorders operands, changes the form signature and forces a
JIT compile of a form that is already in the cache. Comparing counts as numbers, as UFL already
does for Coefficients, keeps the relative order of a form's constants, which is a property of the
form, and with it the signature.
"""

from __future__ import annotations

import ufl.sorting
from ufl.constant import Constant


def _cmp_constant(a: Constant, b: Constant) -> int:
    x, y = a.count(), b.count()
    return (x > y) - (x < y)


ufl.sorting._terminal_cmps.setdefault(Constant._ufl_typecode_, _cmp_constant)
