# The MPI tests (README "MPI"): the MPI CLI under mpirun -n 1..4 against the plain CLI, and a rank
# that fails. Registered where the MPI CLI is built (tests/wam-separability-mpi: MPI installed).
find_program(WAM_MPIRUN NAMES mpirun mpiexec HINTS ${MPIEXEC_EXECUTABLE})
if(NOT WAM_MPIRUN)
  return()
endif()
foreach(case separability pairwise groups predict analyze basis basis_per_layer rank_zero_alone
             fault_throw fault_kill fault_last_rank_nan fault_last_rank_corrupt fault_basis_last_rank
             fault_rank_inputs_differ)
  add_test(NAME mpi.${case}
           COMMAND ${WAM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mpi_runs.py ${case} --plain $<TARGET_FILE:wam-separability>
                   --mpi $<TARGET_FILE:wam-separability-mpi> --mpirun ${WAM_MPIRUN} --work ${CMAKE_CURRENT_BINARY_DIR}/work)
  # Up to 4 ranks on the cores: one such test at a time.
  set_tests_properties(mpi.${case} PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
endforeach()
