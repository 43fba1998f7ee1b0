ground_add_test(NAME test_emu SOURCES test_channel.cpp test_inprocess.cpp test_scenario.cpp test_robot.cpp LIBS ground::emu ground::core)
