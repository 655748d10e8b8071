cmake_minimum_required(VERSION 3.22)
project(odil VERSION 0.1.0 LANGUAGES C CXX)

# One-Shot Dual-Arm Imitation Learning (ODIL) in C++17. See README.md and docs/design.md.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(ODIL_WERROR "Treat warnings as errors" OFF)
option(ODIL_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(ODIL_BUILD_TESTS "Build the GoogleTest unit tests" ON)
option(ODIL_FUZZ "Build the libFuzzer targets (Clang only; see scripts/fuzz.sh)" OFF)

include(cmake/OdilModule.cmake)
include(cmake/Fuzz.cmake)

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
find_package(mujoco REQUIRED)
find_package(orocos_kdl REQUIRED)
find_package(NLopt REQUIRED)
find_package(Open3D REQUIRED)
find_package(fcl REQUIRED)
find_package(ompl REQUIRED)
find_package(Threads REQUIRED)  # servo: the global-perception worker (std::async)
# Link libompl.so alone: OMPL_LIBRARIES also names Boost and ODE development libraries that
# libompl-dev does not install (the shared library carries its own dependencies).
find_library(ODIL_OMPL_LIBRARY ompl REQUIRED)
if(ODIL_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()

# Where the MJCF/YAML assets live at run time (overridable with the ODIL_ASSETS environment
# variable; see src/sim/assets.cc).
set(ODIL_ASSET_DIR "${CMAKE_CURRENT_SOURCE_DIR}/assets")

# Modules in dependency order: each may use only the ones listed before it.
set(ODIL_MODULES geometry config camera robot playback kinematics planning perception estimation
                 servo coordination report demo sim tasks trial)
foreach(module ${ODIL_MODULES})
  add_subdirectory(src/${module})
endforeach()
add_subdirectory(apps/odil)
add_subdirectory(tests/integration)
if(ODIL_FUZZ OR ODIL_BUILD_TESTS)
  add_subdirectory(tests/fuzz)  # libFuzzer targets, or their replay tests (tests/fuzz/CMakeLists.txt)
endif()
