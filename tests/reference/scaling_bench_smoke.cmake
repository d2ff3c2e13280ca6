# bench/scaling.py --quick at tiny sizes (not a timed test: it checks that the bench runs end to
# end, every PCA route included, and that every compared row is within |delta hinge| <= 1e-3 of
# scikit-learn's tight SVC).
add_test(NAME scaling_bench_smoke
         COMMAND ${WAM_PYTHON} ${PROJECT_SOURCE_DIR}/bench/scaling.py --quick --commands pairwise
                 --build ${PROJECT_BINARY_DIR} --dir ${PROJECT_BINARY_DIR}/scaling_bench_smoke)
set_tests_properties(scaling_bench_smoke PROPERTIES PASS_REGULAR_EXPRESSION "max \\|delta hinge\\| over every compared row")
