# Defaults of the algo group (AlgoConfig in curriculum_rl/config/schema.py).
{}
