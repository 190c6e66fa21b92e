glove_layer(io DEPS glove_model glove_render PNG::PNG nlohmann_json::nlohmann_json)
