# Test of cmake/version.cmake, the script that writes adaptune/version.h at every build: in a
# scratch git repository, the header names the commit the tree is at, follows a new commit, and
# is not rewritten (so nothing recompiles) while the commit stays the same.
# Inputs: SCRIPT (cmake/version.cmake), TEMPLATE (src/version.h.in), WORK (a scratch folder),
# GIT (the git executable).
# The scratch repository only: no repository or index of a calling git hook, no signing or hooks
# of the user's configuration.
unset(ENV{GIT_DIR})
unset(ENV{GIT_WORK_TREE})
unset(ENV{GIT_INDEX_FILE})
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/repo/src)
file(COPY ${TEMPLATE} DESTINATION ${WORK}/repo/src)
set(header ${WORK}/generated/adaptune/version.h)
function(git)
  execute_process(COMMAND ${GIT} -C ${WORK}/repo -c user.name=adaptune -c user.email=test@adaptune
                          -c commit.gpgsign=false -c core.hooksPath=${WORK}/no-hooks ${ARGN}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "git ${ARGN}: ${err}")
  endif()
  set(git_out "${out}" PARENT_SCOPE)
endfunction()
function(write_header)
  execute_process(COMMAND ${CMAKE_COMMAND} -DADAPTUNE_SOURCE_DIR=${WORK}/repo
                          -DADAPTUNE_VERSION=9.8.7 -DADAPTUNE_VERSION_HEADER=${header}
                          -DADAPTUNE_GIT_EXECUTABLE=${GIT} -P ${SCRIPT}
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${SCRIPT} failed")
  endif()
endfunction()
function(expect_commit what)
  git(rev-parse --short=12 HEAD)
  file(READ ${header} text)
  if(NOT text MATCHES "kGitCommit = \"${git_out}\";")
    message(FATAL_ERROR "${what}: version.h does not name commit ${git_out}:\n${text}")
  endif()
  if(NOT text MATCHES "kVersion = \"9.8.7\";")
    message(FATAL_ERROR "${what}: version.h does not hold the version 9.8.7:\n${text}")
  endif()
endfunction()

git(init -q)
file(WRITE ${WORK}/repo/a.txt "first\n")
git(add -A)
git(commit -q -m first)
write_header()
expect_commit("first commit")
file(TIMESTAMP ${header} first_stamp "%s" UTC)
file(READ ${header} first_text)

# Same commit: the header keeps its text and its time stamp (one second's wait makes a rewrite
# visible in the stamp).
execute_process(COMMAND ${CMAKE_COMMAND} -E sleep 1.1)
write_header()
file(TIMESTAMP ${header} second_stamp "%s" UTC)
if(NOT first_stamp STREQUAL second_stamp)
  message(FATAL_ERROR "version.h was rewritten for an unchanged commit")
endif()

# A new commit, as after `git pull` in a configured build: the next build names it.
file(WRITE ${WORK}/repo/a.txt "second\n")
git(commit -q -a -m second)
write_header()
expect_commit("second commit")
file(READ ${header} second_text)
if(first_text STREQUAL second_text)
  message(FATAL_ERROR "version.h did not change with the commit")
endif()

# An edited tree is marked dirty.
file(WRITE ${WORK}/repo/a.txt "edited\n")
write_header()
file(READ ${header} text)
if(NOT text MATCHES "-dirty\";")
  message(FATAL_ERROR "version.h does not mark the edited tree dirty:\n${text}")
endif()
message(STATUS "version.h follows the commit of the source tree")
