// flags_probe.cpp again, built with -fopenmp -mavx2 -mfma (tests/CMakeLists.txt).
#include "flags_probe.cpp"
