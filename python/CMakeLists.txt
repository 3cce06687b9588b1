# The Python module `nephele`: the library bound with pybind11 (Debian's pybind11-dev 2.10).
# Debian's Python: configure with -DPython_EXECUTABLE=/usr/bin/python3 where another python3
# comes first on PATH (pyenv); pybind11 2.10 then finds that interpreter's headers.
set(PYBIND11_FINDPYTHON ON)
find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(nephele_python MODULE nephele_module.cpp)
set_target_properties(nephele_python PROPERTIES OUTPUT_NAME nephele
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(nephele_python PRIVATE nephele_lib nephele_warnings)
target_compile_definitions(nephele_python PRIVATE NEPHELE_VERSION="${PROJECT_VERSION}")
# cmake --install puts it under the prefix where that interpreter looks (Debian's
# /usr/local/lib/python3.11/dist-packages for the default prefix), or NEPHELE_PYTHON_INSTALL_DIR.
set(NEPHELE_PYTHON_INSTALL_DIR
    "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE PATH "Where cmake --install puts the Python module (relative: under CMAKE_INSTALL_PREFIX)")
install(TARGETS nephele_python LIBRARY DESTINATION ${NEPHELE_PYTHON_INSTALL_DIR})
# The modules it opens on first use (GDAL, OpenCV, OpenVDB; util/module.h) go beside it, where
# it looks first; the installed path is also compiled in, as the last place to look.
install(TARGETS ${NEPHELE_MODULES} LIBRARY DESTINATION ${NEPHELE_PYTHON_INSTALL_DIR})
cmake_path(ABSOLUTE_PATH NEPHELE_PYTHON_INSTALL_DIR BASE_DIRECTORY ${CMAKE_INSTALL_PREFIX}
           OUTPUT_VARIABLE nephele_module_install_dir)
set_property(SOURCE ${PROJECT_SOURCE_DIR}/src/nephele/util/module.cpp DIRECTORY ${PROJECT_SOURCE_DIR}/src/nephele
             APPEND PROPERTY
             COMPILE_DEFINITIONS NEPHELE_MODULE_INSTALL_DIR="${nephele_module_install_dir}")

if(NEPHELE_BUILD_TESTS)
  # pytest over the module (tests/python); its exit status 5 (no test collected) fails too.
  add_test(NAME python COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                               ${PROJECT_SOURCE_DIR}/tests/python)
  set_tests_properties(python PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;NEPHELE_CLI=$<TARGET_FILE:nephele>;NEPHELE_ROOT=${PROJECT_SOURCE_DIR}"
    TIMEOUT 300)
endif()
