glove_layer(render DEPS glove_model OpenMP::OpenMP_CXX)
