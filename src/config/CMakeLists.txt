odil_module(config SOURCES yaml_node.cc output_dir.cc user_path.cc DEPS Eigen3::Eigen yaml-cpp)
odil_test(config_test SOURCES test/yaml_node_test.cc test/output_dir_test.cc test/user_path_test.cc
          DEPS odil::config)
