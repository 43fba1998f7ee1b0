# Unit tests of ground_core (pure C++). One executable per module; add yours to the list.
ground_add_test(NAME test_jsonconf SOURCES test_jsonconf.cpp LIBS ground_core)
