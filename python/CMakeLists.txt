# The Python package `pdma`: the pybind11 extension pdma._pdma (target pdma_python) and the pure-Python modules of
# python/pdma/, assembled in ${PROJECT_BINARY_DIR}/python/pdma (PYTHONPATH=build/python) and installed by
# `cmake --install` into PDMA_PYTHON_INSTALL_DIR. Built when pybind11 and a Python 3 with numpy are found; the
# Debian interpreter /usr/bin/python3 is preferred (the one that has numpy, pytest, networkx, h5py, torch, onnx).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter the pdma module is built for")
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module QUIET)
if(NOT Python_FOUND)
  message(STATUS "pdma Python module: no Python 3 development files found; not built")
  set(PDMA_HAVE_PYTHON OFF PARENT_SCOPE)
  return()
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "pdma Python module: pybind11 not found (Debian: pybind11-dev); not built")
  set(PDMA_HAVE_PYTHON OFF PARENT_SCOPE)
  return()
endif()
set(PDMA_HAVE_PYTHON ON PARENT_SCOPE)
set(PDMA_PYTHON_EXECUTABLE ${Python_EXECUTABLE} PARENT_SCOPE)

set(PDMA_PYTHON_SOURCES src/module.cpp)
set(PDMA_PYTHON_FILES pdma/__init__.py pdma/topology.py)
set(PDMA_PYTHON_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
    CACHE PATH "Where `cmake --install` puts the pdma package (relative to the prefix)")

pybind11_add_module(pdma_python MODULE NO_EXTRAS ${PDMA_PYTHON_SOURCES})  # NO_EXTRAS: no LTO (faster builds)
set_target_properties(pdma_python PROPERTIES OUTPUT_NAME _pdma
                                             LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/pdma)
target_link_libraries(pdma_python PRIVATE pdma::infer pdma::pinning pdma::microgrid pdma::core
                                          nlohmann_json::nlohmann_json pdma_internal)

set(_pdma_py_out)
foreach(f ${PDMA_PYTHON_FILES})
  add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${CMAKE_CURRENT_BINARY_DIR}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${f} COMMENT "pdma python: ${f}")
  list(APPEND _pdma_py_out ${CMAKE_CURRENT_BINARY_DIR}/${f})
endforeach()
add_custom_target(pdma_python_files ALL DEPENDS ${_pdma_py_out})
add_dependencies(pdma_python pdma_python_files)

install(TARGETS pdma_python LIBRARY DESTINATION ${PDMA_PYTHON_INSTALL_DIR}/pdma COMPONENT python)
install(FILES ${PDMA_PYTHON_FILES} DESTINATION ${PDMA_PYTHON_INSTALL_DIR}/pdma COMPONENT python)
