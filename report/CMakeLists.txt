# Figures (cairo: axes, text, PNG encoding) and the HTML calibration report. Beside the solver
# layers: it only reads their results.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
glove_layer(report DEPS glove_io glove_track glove_calibrate PkgConfig::CAIRO)
