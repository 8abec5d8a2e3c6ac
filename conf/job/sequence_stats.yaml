# The solver on `sequences` random legal contact sequences of `trials` tasks per group: feasible fraction,
# iterations and time. Example: python -m contactplan job=sequence_stats trials=5
name: sequence_stats
tasks: [[S], [L], [R], [SC], [P]]
sequences: 100
objective: null
