# Closed-loop tests: controllers from servo/coordination driven against the simulated world
# through the robot::Robot / robot::RgbdCamera interfaces (ground truth only in the checks).
if(NOT ODIL_BUILD_TESTS OR NOT TARGET odil_sim OR NOT TARGET odil_servo)
  return()
endif()
file(GLOB ODIL_INTEGRATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
if(ODIL_INTEGRATION_TESTS)
  odil_test(integration_test SOURCES ${ODIL_INTEGRATION_TESTS}
            DEPS odil::servo odil::sim odil::kinematics LABELS sim)
endif()
