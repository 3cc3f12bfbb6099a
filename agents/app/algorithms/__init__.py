"""The benchmark of algorithms from scratch (``tether-rl algorithms``): what each algorithm learns from the env
alone, with no teacher and no law, in the same budget of env steps, over seeds.

:mod:`~agents.app.algorithms.plan` chooses and checks the configs, the shared budget and the runs and trains them
(on Ray, or in this process); :mod:`~agents.app.algorithms.report` judges each run and the yo-yo law on the same
benchmark episodes and aggregates over seeds with rliable; :mod:`~agents.app.algorithms.table` and
:mod:`~agents.app.algorithms.curves` write the table and the learning curves.
"""
