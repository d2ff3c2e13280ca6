# `wam-separability dynamics` (least-squares latent maps: a planted linear map recovered, a
# quadratic layer reported as a poor fit, the chain to lqr) and `overlap` (against scipy's principal
# angles) on dumps and dynamics files written with h5py (tests/reference/dynamics_command_check.py).
add_test(NAME dynamics_command
         COMMAND ${WAM_PYTHON} ${PROJECT_SOURCE_DIR}/tests/reference/dynamics_command_check.py $<TARGET_FILE:wam-separability>
                 ${PROJECT_BINARY_DIR}/dynamics_command)
