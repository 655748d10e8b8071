# The odil command-line program: thin wiring of the modules (see docs/cli.md).
if(NOT TARGET odil_sim)
  message(STATUS "odil app: sim module not built yet")
  return()
endif()
# The benchmarks (`odil bench ...`) live in bench/; their sources include the app's shared headers
# (commands.h, run_output.h, ...) from this folder, hence the include directory.
file(GLOB ODIL_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cc)
add_executable(odil ${ODIL_APP_SOURCES})
target_include_directories(odil PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# KDL first among the shared libraries: Debian's libompl exports its own instantiation of
# Eigen::JacobiSVD<MatrixXd> (built against a different Eigen configuration), and when libompl
# precedes liborocos-kdl in the executable's dependencies the dynamic linker binds KDL's calls to
# it; KDL's LMA solver (the `bench kinematics` baseline) then aborts on an Eigen assertion.
target_link_libraries(odil PRIVATE ${orocos_kdl_LIBRARIES})
target_link_libraries(odil PRIVATE odil::sim odil::kinematics odil::perception odil::estimation
                                   odil::config CLI11::CLI11 nlohmann_json::nlohmann_json)
# Modules that appear as they are built (each has sources only once someone writes them).
foreach(module servo coordination demo tasks trial report)
  if(TARGET odil_${module})
    target_link_libraries(odil PRIVATE odil::${module})
  endif()
endforeach()
target_compile_definitions(odil PRIVATE ODIL_VERSION="${PROJECT_VERSION}")
odil_apply_flags(odil)
if(ODIL_BUILD_TESTS)
  # CLI tests drive the real binary (tests/cli/*.sh), as a user would.
  file(GLOB ODIL_CLI_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/cli/*.sh)
  foreach(script ${ODIL_CLI_TESTS})
    get_filename_component(test_name ${script} NAME_WE)
    add_test(NAME cli.${test_name} COMMAND bash ${script} $<TARGET_FILE:odil>)
    set_tests_properties(cli.${test_name} PROPERTIES LABELS "cli" TIMEOUT 300 SKIP_RETURN_CODE 77)
  endforeach()
endif()
