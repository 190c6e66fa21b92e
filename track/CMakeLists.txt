# Pose tracking with a fixed shape, marker localization and part classification (paper Sec. 8).
glove_layer(track DEPS glove_calibrate glove_model glove_render glove_energy glove_solve glove_io)
