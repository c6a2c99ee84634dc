"""`aspirate fit CONFIG`: material parameters from a measured aspiration curve, by least squares
on L with finite-element solves (docs/fitting.md).

The CSV's columns say what was measured: equilibria (`pressure_Pa,length_um`: a neo-Hookean
cell, E fitted) or creep under one suction step (`time_s,length_um`: a viscoelastic cell, any
of E, beta, lambda). Inside, lengths are L/Rp, suctions s = dp/E and times theta = t/lambda;
units appear in the config, the CSV and fit.json only.

Structure exploited so that a fit costs few solves (each checked by a solve at the answer,
fit.json "check", and in tests/test_fit.py):
(a) Elastic. In units of E the problem depends on s = dp/E alone (nu fixed), so one continuation
    over s, seated at the tare of the stiffest cell allowed, gives the tip displacement g(s) for
    every E: L(dp; E) = g(dp/E) - g(tare/E) (elastic equilibria do not depend on the path).
(b) Viscoelastic. With time in units of lambda the problem depends on t/lambda alone but for the
    ramp: one solve per (E, beta) gives f(theta) for every lambda, and dL/dlambda =
    -f'(theta) t/lambda^2 without another solve. A ramp of duration r acts, to first order, as a
    step at its middle, so f is solved with the ramp r/lambda_a of an anchor lambda_a and read at
    theta = (t - r/2)/lambda + r/(2 lambda_a). A solve with the real ramp at the fitted lambda
    checks it; while the rescaling error would move the parameters by more than a quarter of
    their standard error (or 0.3%), the anchor moves to the fitted lambda and the fit repeats.
"""

from aspiration.studies.fit.classic import classic_curve, classic_estimates, creep_step_Pa
from aspiration.studies.fit.data import (
    COLUMNS,
    MAX_DATA_BYTES,
    DataError,
    FitFailed,
    Measured,
    check_data,
    data_path,
    read_data,
)
from aspiration.studies.fit.fitting import FitResult, fit_scene
from aspiration.studies.fit.least_squares import Pass, least_squares_pass, scatter, standard_errors
from aspiration.studies.fit.models import CreepCurve, CreepModel, ElasticModel, Solves
from aspiration.studies.fit.outputs import RESULT_FILES, dense_curve, summary, write_outputs

__all__ = [
    "COLUMNS",
    "MAX_DATA_BYTES",
    "RESULT_FILES",
    "CreepCurve",
    "CreepModel",
    "DataError",
    "ElasticModel",
    "FitFailed",
    "FitResult",
    "Measured",
    "Pass",
    "Solves",
    "check_data",
    "classic_curve",
    "classic_estimates",
    "creep_step_Pa",
    "data_path",
    "dense_curve",
    "fit_scene",
    "least_squares_pass",
    "read_data",
    "scatter",
    "standard_errors",
    "summary",
    "write_outputs",
]
