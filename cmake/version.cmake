# Writes the program version header, adaptune/version.h: the project version plus the git
# commit of the source tree (git describe --always --dirty), or "unknown" outside a git clone.
# Run at configure time (include) and at every build (cmake -P, the adaptune_version target), so
# that a rebuild after new commits records the new commit. configure_file rewrites the header
# only when its text changes, so an unchanged commit recompiles nothing.
# Inputs: ADAPTUNE_SOURCE_DIR, ADAPTUNE_VERSION, ADAPTUNE_VERSION_HEADER.
execute_process(COMMAND git -C ${ADAPTUNE_SOURCE_DIR} describe --always --dirty --abbrev=12
                OUTPUT_VARIABLE ADAPTUNE_GIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT ADAPTUNE_GIT)
  set(ADAPTUNE_GIT "unknown")
endif()
set(PROJECT_VERSION ${ADAPTUNE_VERSION})
configure_file(${ADAPTUNE_SOURCE_DIR}/src/version.h.in ${ADAPTUNE_VERSION_HEADER} @ONLY)
