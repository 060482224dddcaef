# Writes the program version header, adaptune/version.h: the project version plus the git
# commit of the source tree (git describe --always --dirty), or "unknown" outside a git clone or
# without git. Run at configure time (include) and at every build (cmake -P, the adaptune_version
# target), so that a rebuild after new commits records the new commit. configure_file rewrites
# the header only when its text changes: a new commit, or the tree turning dirty or clean.
# Inputs: ADAPTUNE_SOURCE_DIR, ADAPTUNE_VERSION, ADAPTUNE_VERSION_HEADER, ADAPTUNE_GIT_EXECUTABLE
# (empty or unset: "unknown").
set(ADAPTUNE_GIT "")
if(ADAPTUNE_GIT_EXECUTABLE)
  execute_process(COMMAND ${ADAPTUNE_GIT_EXECUTABLE} -C ${ADAPTUNE_SOURCE_DIR} describe --always
                          --dirty --abbrev=12 OUTPUT_VARIABLE ADAPTUNE_GIT
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
endif()
if(NOT ADAPTUNE_GIT)
  set(ADAPTUNE_GIT "unknown")
endif()
set(PROJECT_VERSION ${ADAPTUNE_VERSION})
configure_file(${ADAPTUNE_SOURCE_DIR}/src/version.h.in ${ADAPTUNE_VERSION_HEADER} @ONLY)
