"""``harness reproduce``: the paper's evaluation experiments (Sensors 2020, 20, 4468, Sec. 4).

One module per job:

* :mod:`.paper`: the values the paper reports, each with where it says so;
* :mod:`.scan`: Figs. 6-7, CoP samples and bounds per frequency (``harness frequency-scan``);
* :mod:`.maps`: Figs. 8-9, bandwidth map and largest magnitudes (``harness bandwidth``,
  ``harness magnitude``);
* :mod:`.table1`: Table 1, success rate and CoP error per controller, time-matched too;
* :mod:`.plots`: the figures the sweep plots do not draw;
* :mod:`.scales`: the ``--scale quick|paper`` presets and where results go by default;
* the click group ``reproduce`` and its commands are :mod:`harness.cli.reproduce`.
"""
