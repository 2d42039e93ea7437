# netsim firmware core. Under ESP-IDF (ESP_PLATFORM set) this file is a component; otherwise
# it is a host project: a static library, cmocka unit tests, vector replay and fuzzers.
cmake_minimum_required(VERSION 3.16)

set(NS_CORE_SOURCES
    src/ns_mem.c
    src/ns_crc.c
    src/ns_codec.c
    src/ns_map.c
    src/ns_atop.c
    src/ns_merge.c
    src/ns_digest.c
    src/ns_pde.c
    src/ns_node.c
    src/ns_sha256.c
    src/ns_auth.c
    src/ns_fixed.c
    src/ns_ekf.c
    src/ns_sense.c
    src/ns_robot.c
    src/ns_detmath.c
    src/ns_tfc.c
    src/ns_tfc_plan.c
    src/ns_nbr.c)

# No fused multiply-add anywhere in the core: ns_detmath and ns_tfc must round every product
# and sum on its own to stay bit-identical with Python (docs/decisions/0801-determinism-rule.md).
set(NS_FP_FLAGS -ffp-contract=off)

# The robot's firmware image: NS_CFG_ROBOT_IMAGE marks it (ns_config.h; decision 0897 as
# superseded by 0891); tools/size_check.py builds with the same define.
if(ESP_PLATFORM)
    # The component leaves app_main to the application (port/esp_idf/example). Its public
    # headers include only esp_err.h (esp_common, always available): every IDF component it
    # calls is private.
    idf_component_register(
        SRCS ${NS_CORE_SOURCES} port/common/ns_port_robot.c port/esp_idf/ns_port_esp.c
        INCLUDE_DIRS include port/common port/esp_idf
        PRIV_INCLUDE_DIRS src
        PRIV_REQUIRES esp_timer esp_wifi esp_event esp_netif nvs_flash freertos log)
    target_compile_options(${COMPONENT_LIB} PRIVATE ${NS_FP_FLAGS})
    target_compile_definitions(${COMPONENT_LIB} PUBLIC NS_CFG_ROBOT_IMAGE=1)
    return()
endif()

project(netsim_firmware C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

option(NS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NS_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(NS_TESTS "Build the cmocka tests" ON)
# ns_spec.h is generated from protocol/spec/protocol.toml by `python -m netsim_protocol.gen`.
set(NS_SPEC_DIR "${CMAKE_CURRENT_SOURCE_DIR}/include" CACHE PATH "directory holding ns_spec.h")
if(NOT EXISTS "${NS_SPEC_DIR}/ns_spec.h")
    message(FATAL_ERROR "ns_spec.h not found in ${NS_SPEC_DIR}: run `python -m netsim_protocol.gen`")
endif()

add_compile_options(${NS_FP_FLAGS})
# The host builds (tests, sanitizers, fuzzers) keep the changed set, as the simulator's
# binding does (decision 0910); the Xtensa size check builds the MCU default, without it.
add_compile_definitions(NS_CFG_CHANGED_SET=1)
# ... and the digest's per-tile hash cache, as the binding does (decision 0992).
add_compile_definitions(NS_CFG_TILE_HASH_CACHE=1)
# ... and the CRC-32 eight bytes per step, as the binding does (decision 1010).
add_compile_definitions(NS_CFG_CRC32_SLICE8=1)
# ... and the receive entry points over records decoded once (decision 1010).
add_compile_definitions(NS_CFG_DECODED_RX=1)

set(NS_WARNINGS -Wall -Wextra -Werror -Wconversion -Wshadow -Wstrict-prototypes
    -Wmissing-prototypes)

if(NS_FUZZ)
    # The core is instrumented for coverage; the fuzz targets add the libFuzzer main.
    add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
    # A 5 x 4 map (the merge fuzzer's) keeps the node small, so a run re-initialises and
    # snapshots it cheaply: ~10x more executions per second than the 25 x 25 default.
    add_compile_definitions(NS_CFG_MAX_TILES=20)
    set(NS_TESTS OFF)
endif()

if(NS_SANITIZE)
    set(NS_SAN_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all
        -fno-omit-frame-pointer)
    add_compile_options(${NS_SAN_FLAGS})
    add_link_options(${NS_SAN_FLAGS})
endif()

add_library(ns_core STATIC ${NS_CORE_SOURCES} port/host/ns_port_host.c
            port/common/ns_port_robot.c)
target_include_directories(ns_core PUBLIC include port/host port/common ${NS_SPEC_DIR}
                           PRIVATE src)
target_compile_options(ns_core PRIVATE ${NS_WARNINGS})
# sqrt (ns_detmath.c; IEEE 754 makes it correctly rounded) and fmod (ns_tfc.c's Python
# float // and %; exact by definition): no other libm function is called.
target_link_libraries(ns_core PUBLIC m)
set_target_properties(ns_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(NS_TESTS)
    enable_testing()
    find_package(Python3 REQUIRED COMPONENTS Interpreter)
    set(NS_VECTORS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../protocol/vectors")
    file(GLOB_RECURSE NS_VECTOR_FILES CONFIGURE_DEPENDS "${NS_VECTORS_DIR}/*.json")
    # The vectors stay the single source: a generated C table, rebuilt when any JSON changes.
    add_custom_command(
        OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/ns_vectors.c
        COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/tools/vectors_to_c.py
                ${NS_VECTORS_DIR} ${CMAKE_CURRENT_BINARY_DIR}/ns_vectors.c
        DEPENDS ${NS_VECTOR_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/tools/vectors_to_c.py
        COMMENT "Converting protocol/vectors/*.json into a C table")

    foreach(t test_crc test_codec test_map test_atop test_merge test_node test_sha256 test_auth
            test_fixed test_ekf test_tfc test_digest test_port)
        add_executable(${t} tests/${t}.c tests/ns_test_util.c)
        target_link_libraries(${t} ns_core cmocka)
        target_include_directories(${t} PRIVATE src tests)
        target_compile_options(${t} PRIVATE -Wall -Wextra -Werror -Wshadow)
        add_test(NAME ${t} COMMAND ${t})
    endforeach()
    add_executable(test_atop_swar tests/test_atop_swar.c tests/ns_test_util.c src/ns_map.c
                   src/ns_mem.c src/ns_crc.c src/ns_codec.c src/ns_merge.c src/ns_digest.c src/ns_pde.c
                   src/ns_node.c)
    target_link_libraries(test_atop_swar cmocka)
    target_include_directories(test_atop_swar PRIVATE include src tests ${NS_SPEC_DIR})
    target_compile_options(test_atop_swar PRIVATE -Wall -Wextra -Werror -Wshadow)
    add_test(NAME test_atop_swar COMMAND test_atop_swar)

    add_executable(test_vectors tests/test_vectors.c tests/ns_test_util.c
                   ${CMAKE_CURRENT_BINARY_DIR}/ns_vectors.c)
    target_link_libraries(test_vectors ns_core cmocka)
    target_include_directories(test_vectors PRIVATE src tests)
    target_compile_options(test_vectors PRIVATE -Wall -Wextra -Werror -Wshadow)
    add_test(NAME test_vectors COMMAND test_vectors)
endif()

# The ESP-IDF port and its example application, compiled (never linked or run) against the
# stand-ins of ESP-IDF v5.2.3's prototypes in port/esp_idf/standin: no IDF toolchain can be
# had on the build machine (decision 0895). gnu17 as ESP-IDF compiles components; the
# core's warnings plus -Wconversion.
option(NS_ESP_STANDIN "Compile port/esp_idf and its example against the stand-in IDF headers" ON)
if(NS_ESP_STANDIN AND NOT NS_FUZZ)
    add_library(ns_port_esp_standin OBJECT port/esp_idf/ns_port_esp.c
                port/esp_idf/example/main/app_main.c)
    target_include_directories(ns_port_esp_standin PRIVATE port/esp_idf/standin port/esp_idf
                               port/common include ${NS_SPEC_DIR})
    set_target_properties(ns_port_esp_standin PROPERTIES C_STANDARD 17 C_EXTENSIONS ON)
    target_compile_definitions(ns_port_esp_standin PRIVATE NS_CFG_ROBOT_IMAGE=1)
    target_compile_options(ns_port_esp_standin PRIVATE ${NS_WARNINGS})
endif()

if(NS_FUZZ)
    foreach(f decode_fuzzer merge_fuzzer auth_decode_fuzzer digest_fuzzer)
        add_executable(${f} fuzz/${f}.c)
        target_link_libraries(${f} ns_core)
        target_include_directories(${f} PRIVATE src)
        target_compile_options(${f} PRIVATE -fsanitize=fuzzer,address,undefined ${NS_WARNINGS})
        target_link_options(${f} PRIVATE -fsanitize=fuzzer)
    endforeach()
endif()
