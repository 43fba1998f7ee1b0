# The install, as a user gets it: `cmake --install` into a staging prefix (fixture
# install_stage), then from outside the source tree the installed binary runs an emulated
# circle and the gains check (install_runs), a consumer project links ground::core and
# ground::robotlink through find_package(ground) (install_find_package), and bash, on a
# pseudo-terminal, completes `ground t<TAB>` and `ground tx --traj <TAB>` with the installed
# completion (install_bash_completion), and so do zsh and fish (install_zsh_completion,
# install_fish_completion).
set(stage ${CMAKE_CURRENT_BINARY_DIR}/stage)
ground_add_test(NAME install_stage TIMEOUT 120
  COMMAND bash -c "rm -rf '${stage}' && '${CMAKE_COMMAND}' --install '${PROJECT_BINARY_DIR}' --prefix '${stage}' >/dev/null")
set_tests_properties(install_stage PROPERTIES FIXTURES_SETUP staged)
ground_add_test(NAME install_runs TIMEOUT 120
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_installed.sh ${stage})
ground_add_test(NAME install_find_package TIMEOUT 300
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_find_package.sh ${stage}
          ${CMAKE_CURRENT_SOURCE_DIR}/consumer ${CMAKE_C_COMPILER} ${CMAKE_CXX_COMPILER}
          ${PROJECT_VERSION} "${CMAKE_CXX_FLAGS}" "${CMAKE_EXE_LINKER_FLAGS}")
find_package(Python3 COMPONENTS Interpreter)
ground_add_test(NAME install_bash_completion TIMEOUT 60
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_completion.py ${stage})
# zsh (interactive, on a pty, TAB) and fish (complete -C) with the installed scripts; skipped
# (exit 77, saying so) only when the shell is not installed (scripts/setup installs both).
foreach(sh zsh fish)
  ground_add_test(NAME install_${sh}_completion TIMEOUT 60
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_shell_completion.py ${sh} ${stage})
  set_tests_properties(install_${sh}_completion PROPERTIES SKIP_RETURN_CODE 77)
endforeach()
set_tests_properties(install_runs install_find_package install_bash_completion
  install_zsh_completion install_fish_completion PROPERTIES
  FIXTURES_REQUIRED staged LABELS install)
