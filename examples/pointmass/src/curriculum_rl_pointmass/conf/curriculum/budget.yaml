# A fixed schedule: each stage for a frame budget (deterministic in frames).
name: budget
