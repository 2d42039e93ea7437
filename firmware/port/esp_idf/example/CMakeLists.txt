# An ESP-IDF application around the netsim component (the firmware/ directory, component name
# "firmware"): `idf.py set-target esp32s3 build` here with a real ESP-IDF >= 5.0. CI cannot
# run idf.py (no IDF on the build machine); it compiles main/app_main.c against the stand-in
# headers instead (firmware/test.sh, decision 0895).
cmake_minimum_required(VERSION 3.16)
set(EXTRA_COMPONENT_DIRS "${CMAKE_CURRENT_LIST_DIR}/../../..")
include($ENV{IDF_PATH}/tools/cmake/project.cmake)
project(netsim_robot)
