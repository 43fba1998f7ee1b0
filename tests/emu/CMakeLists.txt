ground_add_test(NAME test_emu SOURCES test_channel.cpp test_inprocess.cpp LIBS ground::emu ground::core)
