; Blocks fold: the mission, each task, each constraint's block.
[
  (mission)
  (task_body)
  (constraint_block)
] @fold
