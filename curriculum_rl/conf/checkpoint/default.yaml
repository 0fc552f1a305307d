# Defaults of the checkpoint group (CheckpointConfig in curriculum_rl/config/schema.py).
{}
