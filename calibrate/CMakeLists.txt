glove_layer(calibrate DEPS glove_model glove_render glove_energy glove_solve glove_io)
