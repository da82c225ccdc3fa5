"""Robustness sweeps: many trials over a grid of platform motions, run in parallel.

One module per job:

* :mod:`.ranges` parses ``start:stop:step`` and comma lists of frequencies and magnitudes;
* :mod:`.specs` names one trial (:class:`~.specs.TrialSpec`) and its deterministic id;
* :mod:`.worker` runs a trial in a worker process, reusing one closed loop per controller;
* :mod:`.executors` (serial), :mod:`.process_pool` (worker processes) and :mod:`.dask_pool`
  (a Dask cluster) run trials and retry the trials of a worker that died;
* :mod:`.store` owns the output folder: ``trials.csv`` appended row by row, the manifest,
  resume; :mod:`.tables` checks a resumed folder's tables against their schema and grid;
* :mod:`.limits` states the largest sizes a sweep accepts; :mod:`.bisection` is the
  arithmetic of the magnitude search;
* :mod:`.runner` joins them: a trial already in the store is never run again;
* :mod:`.progress` is the progress bar, :mod:`.cells` aggregates trials into cells;
* :mod:`.bandwidth`, :mod:`.adaptive`, :mod:`.magnitude`, :mod:`.frequency` are the sweeps
  (Figs. 8, 8 refined near the boundary, 9, 6-7 of the paper).
"""
