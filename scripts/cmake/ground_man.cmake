# One subcommand's man page, ground-SUB(1), by help2man over `ground SUB --help`, its NAME line
# the subcommand's one-line description: the first line of that help, which is the description
# the CLI definition gives the subcommand (add_subcommand in src/cli/cmd_SUB.cpp).
#   cmake -DGROUND=... -DSUB=tx -DHELP2MAN=... -DVERSION=0.1.0 -DOUT=.../ground-tx.1 -P ground_man.cmake
execute_process(COMMAND ${GROUND} ${SUB} --help OUTPUT_VARIABLE help RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ground ${SUB} --help exited ${rc}")
endif()
string(REGEX MATCH "^[^\n]*" description "${help}")
if(description STREQUAL "" OR description MATCHES "^Usage:")
  message(FATAL_ERROR "ground ${SUB} --help does not start with the subcommand's description")
endif()
execute_process(
  COMMAND ${HELP2MAN} --no-info --no-discard-stderr --section=1 "--help-option=${SUB} --help"
          "--version-string=ground-${SUB} ${VERSION}" "--name=${description}" --output=${OUT}
          ${GROUND}
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "help2man for ground ${SUB} exited ${rc}")
endif()
