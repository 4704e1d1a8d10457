"""The paper's experiments and the studies beyond it: ``python -m experiments NAME --out DIR``.

One module per experiment; each has ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> summary``, and runs on its own as ``python -m experiments.MODULE``.
"""

#: Experiment name -> module (imported on demand).
EXPERIMENTS = {
    "case1": "experiments.case1",
    "case2": "experiments.case2",
    "sim-human": "experiments.sim_human",
    "two-operators": "experiments.two_operators",
    "backup": "experiments.backup",
    "state-reduction": "experiments.state_reduction",
    "adaptation": "experiments.adaptation",
    "sensing": "experiments.sensing",
}
