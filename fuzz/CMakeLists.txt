# libFuzzer targets for the generated model and the C harness's readers (clang only):
#   cmake -S fuzz -B build-fuzz -DCMAKE_C_COMPILER=clang -DMODEL_DIR=generated/puma3 -DMODEL_NAME=puma3
#   cmake --build build-fuzz && build-fuzz/fuzz_controller -max_total_time=60 fuzz/corpus/controller
# (the tests run a repeatable budget instead: -runs=N -seed=1 -reload=0 under setarch -R,
#  tests/test_reliability.py)
# Long run of a reader (10^8 executions; corpus copied to a scratch folder, which grows):
#   cp -r fuzz/corpus/scenario /tmp/sc && build-fuzz/fuzz_scenario -runs=100000000 -dict=fuzz/scenario.dict /tmp/sc
#   cp -r fuzz/corpus/reference /tmp/rf && build-fuzz/fuzz_reference -runs=100000000 -dict=fuzz/reference.dict /tmp/rf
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

# the harness's scenario and reference readers, with the harness's model_config.h (its own folder:
# the name is the one of the generated-code targets' header above)
set(HARNESS "${CMAKE_CURRENT_SOURCE_DIR}/../c_harness")
configure_file("${HARNESS}/model_config.h.in" harness/model_config.h @ONLY)
foreach(target scenario reference)
  add_executable(fuzz_${target} fuzz_${target}.c "${HARNESS}/scenario.c")
  target_include_directories(fuzz_${target} PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/harness" "${HARNESS}"
                             "${CMAKE_CURRENT_SOURCE_DIR}" "${MODEL_DIR}")
  target_compile_options(fuzz_${target} PRIVATE ${SAN} -std=c99 -Wall -Wextra -Werror)
  target_link_options(fuzz_${target} PRIVATE ${SAN})
  target_link_libraries(fuzz_${target} PRIVATE m)
endforeach()
