# The double pendulum's survival bonus falls stage by stage to the final task's.
name: survival_bonus
