"""The paper's experiments and the studies beyond it: ``python -m experiments NAME --out DIR``.

One module per experiment; each has ``NAME``, ``HELP``, ``DEFAULTS`` and ``QUICK`` (seeds
and games), and ``run(args, settings) -> (rows, summary, figure names)``; the common
options and outputs are in :mod:`experiments._common`. Each runs on its own as
``python -m experiments.MODULE``; docs/experiments.md sets the results beside the paper.
"""

#: Experiment name -> module (imported on demand).
EXPERIMENTS = {
    "case1": "experiments.case1",
    "case2": "experiments.case2",
    "premise": "experiments.premise",
    "sim-human": "experiments.sim_human",
    "two-operators": "experiments.two_operators",
    "backup": "experiments.backup",
    "state-reduction": "experiments.state_reduction",
    "adaptation": "experiments.adaptation",
    "sensing": "experiments.sensing",
    "skills": "experiments.skills",
    "headroom": "experiments.headroom",
}
