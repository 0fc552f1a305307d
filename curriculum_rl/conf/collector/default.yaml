# Defaults of the collector group (CollectorConfig in curriculum_rl/config/schema.py).
{}
