# No-swing control for bench/tennis_table.py: the tennis swing's duration with every joint held
# at zero. Left-arm variance measured with it is what a technique gives without the swing
# (gravity settling, start transients); it must be far below the swing's.
joints: [right_shoulder_x]
times: [0.0, 3.7]
frames: [[0.0], [0.0]]
