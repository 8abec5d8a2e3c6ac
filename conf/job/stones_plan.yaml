# One stepping-stone map from `seed` (or `task_file`): search, execute, write the plan and figures.
name: stones_plan
frames: true             # replay the plan with the simulator's offscreen renderer into frames.png
frame_every_s: 0.25      # s between frames of the strip
