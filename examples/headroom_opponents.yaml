# The headroom control against the two other opponents, 20 paired games per policy each
# (sizes declared in docs/agents.md before the run); one run per opponent, one worker each.
#   RAY_worker_niceness=0 ray start --head --num-cpus 2   # workers at normal priority
#   python -m experiments sweep examples/headroom_opponents.yaml --backend ray --address auto \
#       --out outputs/headroom_opponents
experiment: headroom
grid:
  opponent: [opponent_defensive, opponent_aggressive]
seeds: [0]
games: 20
settings:
  workers: 1
