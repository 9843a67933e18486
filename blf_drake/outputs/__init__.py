"""What a user looks at: figures, tables, the animation, the notebooks.

- :mod:`.plots`, :mod:`.parameter_plots`, :mod:`.gain_plots`,
  :mod:`.sweep_plots` and :mod:`.plot_layout`: matplotlib figures of runs
  (θ̂ among them), gain designs and sweeps;
- :mod:`.tables`: the command line's tables;
- :mod:`.animation`: a run recorded in Meshcat as one HTML file;
- :mod:`.notebook_runner`: executes the project's notebooks.

The only subpackage that imports matplotlib. Uses: :mod:`blf_drake.design`,
:mod:`blf_drake.sweep`, :mod:`blf_drake.scenario` and everything below.
"""
