# The double pendulum's start states widen stage by stage.
name: start_noise
