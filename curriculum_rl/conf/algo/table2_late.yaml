# The reference's late-curriculum PPO settings (the paper's Table 2, "after step 25").
gae_lambda: 0.95
entropy_coeff: 3.0e-5
clip_epsilon: 0.2
lr: 2.5e-5
steps_per_env: 4096
minibatch_size: 1024
max_grad_norm: 0.8
