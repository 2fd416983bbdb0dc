"""Every scenario in one run and one page: ``labkit reproduce all`` and ``labkit demo``.

- :mod:`labkit.report.compare` pairs our numbers with the thesis' in a scenario's rows and gives
  the scenario a status (reproduced / differs / not comparable / failed) with its reason;
- :mod:`labkit.report.run` runs scenarios one after the other, a failure reported and the rest
  carried on, each result written as JSON beside its figures;
- :mod:`labkit.report.html` writes the self-contained ``report.html`` (images embedded, no
  network);
- :mod:`labkit.report.machine` says what the run ran on (versions, CPU, cores).
"""
