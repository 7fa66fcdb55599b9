# Host tests of the firmware's portable modules (gcc, CMake + ctest):
#
#   cmake -S firmware/test -B firmware/build/host && cmake --build firmware/build/host -j2
#   ctest --test-dir firmware/build/host --output-on-failure
#
# test_protocol, test_watchdog, test_app: every vector of docs/protocol_vectors.json (turned
# into vectors.h at build time by tools/gen_vectors.py); test_fuzz: the receiver under random,
# truncated, bit-flipped and spliced streams. All four run under AddressSanitizer and
# UndefinedBehaviorSanitizer with recovery off: any out-of-bounds access or undefined
# behaviour aborts the test. libsolartrack_plant is the C plant model as a shared library,
# compared with the Python kernels by test/firmware/test_plant_model.py.
cmake_minimum_required(VERSION 3.16)
project(solartrack_firmware_host C)
enable_testing()

set(FW ${CMAKE_CURRENT_SOURCE_DIR}/..)
set(REPO ${FW}/..)
find_package(Python3 REQUIRED COMPONENTS Interpreter)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(WARNINGS -Wall -Wextra -Werror -Wshadow -Wundef -Wconversion -Wno-sign-conversion)
set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)

set(VECTORS_JSON ${REPO}/docs/protocol_vectors.json)
set(VECTORS_H ${CMAKE_CURRENT_BINARY_DIR}/gen/vectors.h)
add_custom_command(
  OUTPUT ${VECTORS_H}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/gen
  COMMAND ${Python3_EXECUTABLE} ${FW}/tools/gen_vectors.py ${VECTORS_JSON} ${VECTORS_H}
  DEPENDS ${VECTORS_JSON} ${FW}/tools/gen_vectors.py
  COMMENT "vectors.h from docs/protocol_vectors.json")
add_custom_target(vectors DEPENDS ${VECTORS_H})

# The portable modules, built once with the sanitizers for every test.
add_library(fw_core STATIC ${FW}/src/protocol.c ${FW}/src/watchdog.c ${FW}/src/app.c)
target_include_directories(fw_core PUBLIC ${FW}/src)
target_compile_options(fw_core PRIVATE ${WARNINGS} -O1 -g ${SANITIZE})
target_link_options(fw_core PUBLIC ${SANITIZE})

foreach(name protocol watchdog app fuzz)
  add_executable(test_${name} test_${name}.c)
  add_dependencies(test_${name} vectors)
  target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/gen
                             ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(test_${name} PRIVATE ${WARNINGS} -O1 -g ${SANITIZE})
  target_link_libraries(test_${name} PRIVATE fw_core)
endforeach()

add_test(NAME protocol COMMAND test_protocol)
add_test(NAME watchdog COMMAND test_watchdog)
add_test(NAME app COMMAND test_app)
# A few million bytes from a seeded PRNG, bounded to a few seconds.
add_test(NAME fuzz COMMAND test_fuzz --seed 20261217 --bytes 8000000 --seconds 8)
set_tests_properties(protocol watchdog app fuzz PROPERTIES TIMEOUT 60)

# The plant model for the Python comparison: optimised as on the target, no contraction of
# a * b + c into fused multiply-adds (the Python kernels round every operation).
add_library(solartrack_plant SHARED ${FW}/src/plant_model.c plant_host.c)
target_include_directories(solartrack_plant PRIVATE ${FW}/src)
target_compile_options(solartrack_plant PRIVATE ${WARNINGS} -O2 -ffp-contract=off)
target_link_libraries(solartrack_plant PRIVATE m)
