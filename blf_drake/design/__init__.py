"""``python -m blf_drake design``'s machinery: gains from the theorem's
conditions.

- :mod:`.gains`: :func:`.gains.design_gains`, a scenario in, a design out;
- :mod:`.search`: the one-number search behind it;
- :mod:`.assess`: one design judged (conditions and margins, V(0), the
  certified bound, τ(0) against the effort limits);
- :mod:`.load`: how near Δ the errors get while θ̂ has not learned;
- :mod:`.linearization`: the loop linearized along the trajectory (fastest
  rate, RK2's stable step, the largest sample period);
- :mod:`.report` and :mod:`.scenario_file`: the table, the JSON and the
  figures; the designed scenario as a file;
- :mod:`.skeleton`: ``init``'s scenario for a new arm, before its gains.

Uses: :mod:`blf_drake.scenario` and everything below it. Independent of
:mod:`blf_drake.sweep`.
"""
