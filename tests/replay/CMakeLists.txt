# `ground replay`: the analysis of synthetic logs worked by hand (library), and the real binary
# run as a separate process on real logs made by `ground tx --emulate`.
ground_add_test(NAME test_replay_analysis SOURCES test_analysis.cpp LIBS ground::core ground::robotlink LABELS replay)
ground_add_test(NAME test_replay_cli SOURCES test_replay_cli.cpp LIBS test_support LABELS replay TIMEOUT 300)
add_dependencies(test_replay_cli ground)
