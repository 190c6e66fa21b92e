glove_layer(solve DEPS Eigen3::Eigen OpenMP::OpenMP_CXX)
