"""Identification of an arm's parameters from logged runs.

- :mod:`.filtering`: one zero-phase low-pass filter for q, v, τ and v̇;
- :mod:`.samples`: the stacked regression of a set of logs, split into
  fitted and held-out samples;
- :mod:`.least_squares`: weighted least squares on the base parameters,
  their covariance and ellipsoid, and the excitation check;
- :mod:`.consistent`: the physically consistent full parameters (an SDP);
- :mod:`.identify`: all of it, and the result file
  (:mod:`blf_drake.model.identified`, a contract).

Uses: :mod:`blf_drake.model`, scipy's signal filters, Drake's solvers.
"""
