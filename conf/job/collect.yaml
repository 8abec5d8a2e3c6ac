# Search data of seeded cube tasks as dataset shards (one per task), resumable and shardable:
#   python -m contactplan +experiment=manip_collect
#   python -m contactplan --multirun +experiment=manip_collect hydra/launcher=joblib hydra.launcher.n_jobs=2 \
#     job.shard=0,1 job.n_shards=2                  (hydra/launcher=submitit_slurm on a SLURM cluster)
# Keys, defaults and units: CollectJobConfig in contactplan/jobs/collect.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: collect
  - _self_
name: collect
