uint8 NON_SPINE=0
uint8 SPINE=1
uint8 BALANCE_SPINE=2
uint8 ADAPTIVE_BALANCE_SPINE=3   # beyond the paper: balance-spine with servo lag compensation and the CoM estimated from the IMU
float64 stride_frequency   # Hz; 0 stops the gait (the robot stands)
uint8 controller           # one of the constants above
float64 spine_amplitude    # rad, alpha of the spine controllers
