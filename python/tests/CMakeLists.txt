# The package's tests (docs/python.md), and the manual's links (docs): Debian's python (WAM_PYTHON)
# with build/python (WAM_PYTHON_PATH) on PYTHONPATH; each writes into its own folder of the build
# tree. Those that need python3-torch exit 77 (CTest: skipped) with one line saying so where it is
# missing; .ci/setup installs it. bit_identity and errors test the compiled extension. OMP_NUM_THREADS=1:
# torch's intra-op threads spun against ctest -j2's other test (python_walqr_end_to_end took 77 s in the
# full suite with two, 20 s with one).
set(tests package api dump_writer interrupted_capture full_disk untrusted_files capture clients steering dynamics walqr walqr_end_to_end reach reach_verdicts gating sequential steering_checks dynamics_figures readme_pytorch docs doctests install)
if(WAM_BUILD_PYTHON)
  list(PREPEND tests bit_identity errors paired_contrast)
endif()
foreach(name IN LISTS tests)
  add_test(NAME python_${name}
           COMMAND ${CMAKE_COMMAND} -E env OMP_NUM_THREADS=1 PYTHONPATH=${WAM_PYTHON_PATH} WAM_CLI=$<TARGET_FILE:wam-separability>
                   WAM_SOURCE_DIR=${PROJECT_SOURCE_DIR} WAM_BUILD_DIR=${PROJECT_BINARY_DIR} WAM_CMAKE=${CMAKE_COMMAND}
                   WAM_PYTHON_INSTALL_DIR=${WAM_PYTHON_INSTALL_DIR}
                   WAM_TEST_DIR=${PROJECT_BINARY_DIR}/python_${name} WAM_EXTENSION=$<BOOL:${WAM_BUILD_PYTHON}>
                   ${WAM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py)
  set_tests_properties(python_${name} PROPERTIES TIMEOUT 120 LABELS python SKIP_RETURN_CODE 77)
endforeach()
# The docstrings' examples (doctest, test_doctests.py): a few seconds of CPU, but some twenty examples that
# each start a sampler, so more wall time under a loaded machine than the others.
set_tests_properties(python_doctests PROPERTIES TIMEOUT 240)

# The committed wamsep/_formats.py (the result files' names for the Python writer and readers) is what
# python/format_names.cmake makes of the C++ headers io/{basis,dynamics,gains}_format.hpp.
add_test(NAME python_format_names
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -DOUTPUT=${PROJECT_BINARY_DIR}/python_format_names/_formats.py
                 -DCOMPARE=${PROJECT_SOURCE_DIR}/python/wamsep/_formats.py -P ${PROJECT_SOURCE_DIR}/python/format_names.cmake)

# The torch 2.x clients and mypy, in .venv-torch2 (.ci/setup; torch2_runner.py: skipped only under
# WAM_NO_VENV=1, a failure when the environment is missing otherwise). The package comes from the build
# tree as for the tests above; the environment's torch 2.x shadows Debian's 1.13.
set(torch2_tests mypy test_torch2_diffusers.py test_torch2_lerobot.py test_torch2_readme.py peers)
foreach(what IN LISTS torch2_tests)
  string(REGEX REPLACE "^test_|\\.py$" "" name "${what}")
  add_test(NAME python_${name}
           COMMAND ${CMAKE_COMMAND} -E env OMP_NUM_THREADS=1 PYTHONPATH=${WAM_PYTHON_PATH} WAM_CLI=$<TARGET_FILE:wam-separability>
                   WAM_SOURCE_DIR=${PROJECT_SOURCE_DIR} WAM_BUILD_DIR=${PROJECT_BINARY_DIR}
                   WAM_TEST_DIR=${PROJECT_BINARY_DIR}/python_${name} WAM_EXTENSION=$<BOOL:${WAM_BUILD_PYTHON}>
                   ${WAM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/torch2_runner.py ${what})
  set_tests_properties(python_${name} PROPERTIES TIMEOUT 180 LABELS "python;torch2" SKIP_RETURN_CODE 77)
endforeach()
# The README's diffusers example imports torch 2 and diffusers, then runs the pipeline twice: about 8 s of
# CPU, but 160 s of wall time were measured at load 11 on 2 cores, near the 180 above.
set_tests_properties(python_torch2_readme PROPERTIES TIMEOUT 300)
