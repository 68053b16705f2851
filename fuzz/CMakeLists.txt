# libFuzzer targets for the generated model (clang only):
#   cmake -S fuzz -B build-fuzz -DCMAKE_C_COMPILER=clang -DMODEL_DIR=generated/puma3 -DMODEL_NAME=puma3
#   cmake --build build-fuzz && build-fuzz/fuzz_controller -max_total_time=60 fuzz/corpus/controller
cmake_minimum_required(VERSION 3.16)
project(uwfuzz C)
set(MODEL_NAME "puma3" CACHE STRING "arm name (symbol prefix)")
set(MODEL_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../generated/${MODEL_NAME}" CACHE PATH "generated model folder")
get_filename_component(MODEL_DIR "${MODEL_DIR}" ABSOLUTE)
string(TOUPPER "${MODEL_NAME}" MODEL_UPPER)
set(SAN -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -g -O1)
configure_file(model_config.h.in model_config.h @ONLY)
foreach(target rnea controller)
  add_executable(fuzz_${target} fuzz_${target}.c "${MODEL_DIR}/${MODEL_NAME}.c")
  target_include_directories(fuzz_${target} PRIVATE "${CMAKE_CURRENT_BINARY_DIR}" "${MODEL_DIR}")
  target_compile_options(fuzz_${target} PRIVATE ${SAN} -std=c99 -Wall -Wextra -Werror)
  target_link_options(fuzz_${target} PRIVATE ${SAN})
  target_link_libraries(fuzz_${target} PRIVATE m)
endforeach()
