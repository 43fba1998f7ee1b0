# Unit tests of ground_core (pure C++). One executable per module; add yours to the list.
ground_add_test(NAME test_jsonconf SOURCES test_jsonconf.cpp LIBS ground_core)
ground_add_test(NAME test_config SOURCES test_config.cpp LIBS ground_core)
ground_add_test(NAME test_gains SOURCES test_gains.cpp LIBS ground_core)
ground_add_test(NAME test_trajectory SOURCES test_trajectory.cpp LIBS ground_core)
ground_add_test(NAME test_plant SOURCES test_plant.cpp LIBS ground_core)
ground_add_test(NAME test_sensors SOURCES test_sensors.cpp LIBS ground_core)
target_include_directories(test_sensors PRIVATE ${PROJECT_SOURCE_DIR}/src/firmware/include)
ground_add_test(NAME test_metrics SOURCES test_metrics.cpp LIBS ground_core)
