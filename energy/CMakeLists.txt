glove_layer(energy DEPS glove_model glove_render)
