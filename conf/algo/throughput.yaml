# Throughput preset: minibatches of whole env rows (8 rows x 128 steps = 1,024 frames), so each
# LSTM call covers long sequences; otherwise the reference's settings.
minibatch_size: 1024
sequence_length: 128
