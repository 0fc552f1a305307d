# No curriculum: the task's final stage from the start (the 'none' ablation).
name: none
