# CLI tests: run the real `ground` binary as a separate process. Add yours to the list.
ground_add_test(NAME test_traj_gains_cli SOURCES test_traj_gains_cli.cpp LIBS test_support LABELS cli)
add_dependencies(test_traj_gains_cli ground)
