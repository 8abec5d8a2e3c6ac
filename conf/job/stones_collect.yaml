# Demonstrations for the locomotion policies (paper Appendix B) as dataset shards, resumable and shardable:
#   python -m contactplan +experiment=stones_collect_multimod | stones_collect_multigoal
#   python -m contactplan --multirun +experiment=stones_collect_multigoal hydra/launcher=joblib \
#     hydra.launcher.n_jobs=2 job.shard=0,1 job.n_shards=2      (hydra/launcher=submitit_slurm on a cluster)
# Keys, defaults and units: StonesCollectJobConfig in contactplan/jobs/stones_collect.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: stones_collect
  - _self_
name: stones_collect
