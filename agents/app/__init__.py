"""The application: the ``tether-rl`` command line and the harnesses it runs.

The benchmark, robustness, the optimal reference and the note reproduced, with their reports and plots.
"""
