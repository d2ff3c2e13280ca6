# `wam-separability lqr` end to end on a real basis output and an h5py-written dynamics file, against
# numpy's Riccati recursion (tests/reference/lqr_command_check.py).
add_test(NAME lqr_command
         COMMAND ${WAM_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/lqr_command_check.py $<TARGET_FILE:wam-separability>
                 ${PROJECT_BINARY_DIR}/lqr_command)
