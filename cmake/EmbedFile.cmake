# Writes OUT, a C++ file defining glove::embedded_template_glb() with the bytes of IN.
file(READ ${IN} hex HEX)
string(LENGTH "${hex}" n)
math(EXPR bytes "${n} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," body "${hex}")
string(REGEX REPLACE "(0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,0x..,)" "\\1\n" body "${body}")
file(WRITE ${OUT} "// Generated from ${IN}; do not edit.\n#include <cstddef>\n#include <span>\nnamespace glove {\nnamespace {\nconst unsigned char kGlb[${bytes}] = {\n${body}};\n}\nstd::span<const unsigned char> embedded_template_glb() { return {kGlb, sizeof kGlb}; }\n}\n")
