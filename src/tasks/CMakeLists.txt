# tasks: the simulated dual-arm tasks (task files, the scripted demonstrator that stands in for
# the human, randomized test conditions, and the evaluator's success predicates). The only
# module besides sim that reads ground truth.
file(GLOB ODIL_TASKS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(NOT ODIL_TASKS_SOURCES OR NOT TARGET odil_sim)
  return()
endif()
odil_module(tasks SOURCES ${ODIL_TASKS_SOURCES}
            DEPS odil::sim odil::kinematics odil::planning odil::coordination odil::demo
                 odil::config yaml-cpp)
file(GLOB ODIL_TASKS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
if(ODIL_TASKS_TESTS AND ODIL_BUILD_TESTS)
  odil_test(tasks_test SOURCES ${ODIL_TASKS_TESTS} DEPS odil::tasks LABELS sim)
endif()
