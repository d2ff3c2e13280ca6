# The binding's tests (README.md, "Python binding"): Debian's python (WAM_PYTHON) with the built
# module on PYTHONPATH; each writes into its own folder of the build tree.
foreach(name bit_identity errors)
  add_test(NAME python_${name}
           COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=$<TARGET_FILE_DIR:wamsep> WAM_CLI=$<TARGET_FILE:wam-separability>
                   WAM_SOURCE_DIR=${PROJECT_SOURCE_DIR} WAM_TEST_DIR=${PROJECT_BINARY_DIR}/python_${name}
                   ${WAM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py)
  set_tests_properties(python_${name} PROPERTIES TIMEOUT 120 LABELS python)
endforeach()
