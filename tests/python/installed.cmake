# ctest Python.InstalledPackage: the Python package as cmake --install puts it.
#   1. cmake --install BUILD_DIR --prefix WORK/prefix installs PYDIR/adaptune/ (the module, the
#      package, _build.py);
#   2. the interpreter, started in an empty directory with only PREFIX/PYDIR on PYTHONPATH and
#      no ADAPTUNE_CONFIG_DIR, imports adaptune from the prefix, and its default case is the
#      installed paper.json;
#   3. its L1 cost J equals the installed adaptune's (cost.json) bit for bit;
#   4. the same after the prefix is moved (nothing installed names the original prefix).
# Arguments (-D): BUILD_DIR WORK PYTHON PYDIR BINDIR DATADIR.
cmake_minimum_required(VERSION 3.20)

include(${CMAKE_CURRENT_LIST_DIR}/../install_helpers.cmake)

file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/cwd)
set(prefix ${WORK}/prefix)
run(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
foreach(f __init__.py _build.py)
  require_file(${prefix}/${PYDIR}/adaptune/${f})
endforeach()
file(GLOB module ${prefix}/${PYDIR}/adaptune/_adaptune*.so)
if(NOT module)
  message(FATAL_ERROR "the extension module is not in ${prefix}/${PYDIR}/adaptune")
endif()

# The check, run by the installed package: where it was imported from, its default case, and
# the cost against the installed CLI's cost.json.
file(WRITE ${WORK}/check.py [=[
import json, os, sys
import adaptune
prefix, cli_json = sys.argv[1], sys.argv[2]
here = os.path.realpath(adaptune.__file__)
assert here.startswith(os.path.realpath(prefix) + os.sep), f"imported from {here}, not {prefix}"
case = os.path.realpath(adaptune.paper_config_path())
want = os.path.realpath(os.path.join(prefix, sys.argv[3], "adaptune", "configs", "paper.json"))
assert case == want, f"default case {case}, not the installed {want}"
J = adaptune.cost(adaptune.load_config(), "l1")["J"]
with open(cli_json) as f:
    cli = json.load(f)["J"]
assert J == cli, f"the installed package's J = {J!r}, the installed adaptune's = {cli!r}"
print(f"installed package: {here}, case {case}, J = {J!r}")
]=])

function(check prefix label)
  run(COMMAND ${prefix}/${BINDIR}/adaptune cost --controller l1 --out ${WORK}/cli-${label}
      WORKING_DIRECTORY ${WORK}/cwd)
  run(COMMAND ${CMAKE_COMMAND} -E env --unset=ADAPTUNE_CONFIG_DIR --unset=PYTHONHOME
              PYTHONPATH=${prefix}/${PYDIR} PYTHONDONTWRITEBYTECODE=1 ${PYTHON} ${WORK}/check.py
              ${prefix} ${WORK}/cli-${label}/cost.json ${DATADIR}
      WORKING_DIRECTORY ${WORK}/cwd OUTPUT said)
  message(STATUS "${label}: ${said}")
endfunction()

check(${prefix} installed)
file(RENAME ${prefix} ${WORK}/moved)
check(${WORK}/moved moved)
file(REMOVE_RECURSE ${WORK})
