# trial::ParseTrialConfig and DumpTrialConfig (trial_config.cc). Its options run the Validate()
# of every module's options structs, so the target links odil::trial (in the clang fuzz build
# this compiles most of the project with instrumentation; only this target needs it).
odil_fuzz_target(fuzz_trial_config
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/fuzz_trial_config.cc
  DEPS odil::trial)
