# Defaults of the eval group (EvalConfig in curriculum_rl/config/schema.py).
{}
