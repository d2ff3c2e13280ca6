# The closed-loop benchmark's smoke test (bench/closed_loop/smoke_test.py): the whole chain of
# bench/closed_loop/run.py --smoke on the committed weights (1 model, 2 MetaWorld tasks, 2
# perturbations, 3 episodes a cell): every stage runs, the dump validates, the outcomes parse and
# reach predict. It runs with the virtual environment .ci/setup makes (.venv: Debian's python3 with
# its site packages plus MetaWorld / MuJoCo from PyPI); without it, it is skipped (exit 77).
set(WAM_BENCH_PYTHON ${PROJECT_SOURCE_DIR}/.venv/bin/python CACHE FILEPATH
    "Python with mujoco and metaworld for the closed-loop benchmark (.ci/setup makes .venv)")
if(EXISTS ${WAM_BENCH_PYTHON})
  set(closed_loop_python ${WAM_BENCH_PYTHON})
else()
  set(closed_loop_python ${WAM_PYTHON})  # the script exits 77 (skipped) without mujoco / metaworld
endif()
add_test(NAME closed_loop_smoke
         COMMAND ${CMAKE_COMMAND} -E env OMP_NUM_THREADS=1 MUJOCO_GL=egl PYTHONPATH=${PROJECT_BINARY_DIR}/python
                 ${closed_loop_python} ${PROJECT_SOURCE_DIR}/bench/closed_loop/smoke_test.py
                 $<TARGET_FILE:wam-separability> ${PROJECT_BINARY_DIR}/closed_loop_smoke)
set_tests_properties(closed_loop_smoke PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 LABELS python)
