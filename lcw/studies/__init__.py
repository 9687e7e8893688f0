"""The studies lcw's scripts run, most of them on the sweep engine (:mod:`lcw.sweeps`):

- :mod:`lcw.studies.grids`: the basin of torso perturbations (``scripts/basin.py``, ``scripts/analyze.py``);
- :mod:`lcw.studies.gait_scan`: the designed gait over its parameters (``scripts/gait_scan.py``);
- :mod:`lcw.studies.disturbance_suite` and its cases :mod:`lcw.studies.disturbance_cases`: pushes, model
  error, slopes and noise for each controller (``scripts/disturb.py``);
- :mod:`lcw.studies.comparison`, :mod:`lcw.studies.comparison_cases` and :mod:`lcw.studies.comparison_table`:
  the controllers side by side under the goals' disturbances (``scripts/disturb.py --suite``), with its
  settings in :mod:`lcw.studies.suite_settings` and its push envelopes in :mod:`lcw.studies.push_envelope`;
- :mod:`lcw.studies.speed`: the gait family checked and walked (``scripts/family.py``);
- :mod:`lcw.studies.sim_to_sim`: the same walk on lcw and on MuJoCo (``scripts/sim_to_sim.py``);
- :mod:`lcw.studies.mfpt` and its results :mod:`lcw.studies.mfpt_report`: the mean first passage time of a
  controller under a stochastic disturbance, by Monte Carlo walks and from the step-to-step chain on a mesh
  (``scripts/metastability.py``);
- :mod:`lcw.studies.machine`: what a measurement was taken on.
"""
