ground_add_test(NAME test_runlog SOURCES test_runlog.cpp LIBS ground::core)
