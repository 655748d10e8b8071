# trial: one test trial end to end (world, placement, servo, adaptation, execution, evaluation).
file(GLOB ODIL_TRIAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(NOT ODIL_TRIAL_SOURCES OR NOT TARGET odil_tasks OR NOT TARGET odil_servo)
  return()
endif()
odil_module(trial SOURCES ${ODIL_TRIAL_SOURCES}
            DEPS odil::tasks odil::servo odil::coordination odil::demo odil::sim odil::playback
                 odil::perception)
file(GLOB ODIL_TRIAL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
if(ODIL_TRIAL_TESTS AND ODIL_BUILD_TESTS)
  odil_test(trial_test SOURCES ${ODIL_TRIAL_TESTS} DEPS odil::trial LABELS sim)
endif()
