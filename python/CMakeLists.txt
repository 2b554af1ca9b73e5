# Python package `maglev` (issue 7, docs/python.md): the pybind11 extension maglev._core and the
# pure-Python package around it, assembled in ${CMAKE_BINARY_DIR}/python/maglev so that
#   PYTHONPATH=build/python /usr/bin/python3 -c "import maglev"
# works without installing anything. Skipped, with a message, when pybind11 or the Python headers
# are missing (`make deps` installs pybind11-dev and python3-dev).
#
# The interpreter is Debian's /usr/bin/python3 (which has python3-numpy) unless
# -DPython3_EXECUTABLE=... is given: a pyenv/venv `python3` first on PATH may lack NumPy.
# Sets MAGLEV_PYTHON_MODULE (ON/OFF) and MAGLEV_PYTHON (the interpreter) in the parent scope.

set(MAGLEV_PYTHON_MODULE OFF PARENT_SCOPE)
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the maglev module")
endif()
if(NOT DEFINED PYTHON_EXECUTABLE AND DEFINED Python3_EXECUTABLE)
  set(PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE FILEPATH "Python interpreter (pybind11)")
endif()

find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "maglev Python module: skipped (needs pybind11-dev and python3-dev; `make deps`)")
  return()
endif()
message(STATUS "maglev Python module: ${Python3_EXECUTABLE} (Python ${Python3_VERSION}), "
               "pybind11 ${pybind11_VERSION}")

set(MAGLEV_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/maglev)

# NO_EXTRAS: no LTO or stripping, so the module runs exactly the core's object code (the same
# results as the CLI, bit for bit).
pybind11_add_module(maglev_python MODULE NO_EXTRAS
  ${CMAKE_CURRENT_SOURCE_DIR}/src/module.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/models.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/linear.cc)
set_target_properties(maglev_python PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${MAGLEV_PYTHON_DIR})
# pybind11 and Python headers come from imported targets, hence SYSTEM: -Werror is ours only.
target_compile_options(maglev_python PRIVATE ${MAGLEV_WARN_FLAGS})
target_link_libraries(maglev_python PRIVATE maglev_core)

# The pure-Python part, copied next to the extension (re-copied when a file changes).
file(GLOB MAGLEV_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/maglev/*.py)
foreach(py_file IN LISTS MAGLEV_PY_FILES)
  get_filename_component(py_name ${py_file} NAME)
  configure_file(${py_file} ${MAGLEV_PYTHON_DIR}/${py_name} COPYONLY)
endforeach()

set(MAGLEV_PYTHON_MODULE ON PARENT_SCOPE)
set(MAGLEV_PYTHON ${Python3_EXECUTABLE} PARENT_SCOPE)
