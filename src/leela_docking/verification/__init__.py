"""bench/verify: seeded docking runs in the lockstep world (``sim.lockstep``), judged in bulk.

- ``suites``: the suite files (config/verification/*.yaml) and the run configurations drawn
  from them, one self-contained JSON-able dict per run;
- ``runner``: one run from its configuration (the same ``DockingSession`` as the robot's core)
  to its record, and many runs on local processes or a Dask cluster;
- ``report``: the records' statistics, the RESULT line, the markdown summary and the plots.
"""
