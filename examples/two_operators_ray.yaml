# Section 4.3 (Figs. 12-15) at the pre-registered size, 3 seeds x 60 games per arm, one run
# per seed on a Ray cluster (the full study's Ray run; docs/results/study-2026-12-18.md).
#   RAY_worker_niceness=0 ray start --head --num-cpus 2   # workers at normal priority
#   python -m experiments sweep examples/two_operators_ray.yaml --backend ray --address auto \
#       --out outputs/study/two_operators_ray
# The pooled verdict over the three seeds: copy the runs' checkpoints into one folder and
#   python -m experiments two-operators --out THAT_FOLDER --seeds 3 --resume
experiment: two-operators
seeds: [0, 1, 2]
games: 60
settings:
  workers: 1
