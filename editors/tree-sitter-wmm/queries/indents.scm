; One level inside each block, back out at its closing brace.
[
  (mission)
  (task_body)
  (constraint_block)
] @indent.begin

"}" @indent.end @indent.branch
