"""Solving a problem: damped Newton (newton), the acceptance checks of one equilibrium
(equilibrium), seating, load continuation and time protocols with their step controllers, the
run that records each state (driver), the derived quantities, and signal handling."""
