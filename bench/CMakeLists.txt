# Benchmarks of the generated code (host): bench_model times rnea, mass_matrix,
# forward_dynamics and controller_step of MODEL_DIR. Used by python -m codegen bench.
cmake_minimum_required(VERSION 3.16)
project(uwbench C)
set(MODEL_NAME "puma3" CACHE STRING "arm name (symbol prefix)")
set(MODEL_DIR "" CACHE PATH "generated model folder")
string(TOUPPER "${MODEL_NAME}" MODEL_UPPER)
configure_file(model_config.h.in model_config.h @ONLY)
file(GLOB MODEL_SOURCES "${MODEL_DIR}/*.c")      # every C file of the model folder (any version)
add_executable(bench_model bench_model.c ${MODEL_SOURCES})
target_include_directories(bench_model PRIVATE "${CMAKE_CURRENT_BINARY_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}" "${MODEL_DIR}")
target_compile_options(bench_model PRIVATE -O2 -std=c99 -fno-math-errno -Wall -Wextra -Werror)
target_compile_definitions(bench_model PRIVATE _POSIX_C_SOURCE=199309L)
target_link_libraries(bench_model PRIVATE m)
