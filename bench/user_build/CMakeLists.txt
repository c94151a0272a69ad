# A user's project: finds the installed deform and builds the same bench
# against deform::cholmod (header-only) and deform::compiled. It sets no
# flags of its own; bench/user_build/run.sh configures it once as a user does
# (Release, nothing else) and once with -march set, to compare the two.
cmake_minimum_required(VERSION 3.16)
project(deform_user_bench LANGUAGES CXX)
find_package(deform CONFIG REQUIRED)
add_executable(user_bench_header user_bench.cpp)
target_link_libraries(user_bench_header PRIVATE deform::cholmod)
add_executable(user_bench_compiled user_bench.cpp)
target_link_libraries(user_bench_compiled PRIVATE deform::compiled)
