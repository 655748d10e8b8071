# sim::LoadScene, LoadObject and CheckMjcfFragment (scene.cc, mjcf_fragment.cc, in odil::sim,
# which the task-file target links already).
odil_fuzz_target(fuzz_scene_loader
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/fuzz_scene_loader.cc
  DEPS odil::sim odil::robot odil::config odil::geometry yaml-cpp)
