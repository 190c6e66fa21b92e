glove_layer(report DEPS glove_io glove_calibrate)
