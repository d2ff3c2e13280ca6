# The package's version: the project's (CMakeLists.txt), which the compiled extension also reports
# (test_package checks that they agree).
__version__ = "0.1.0"
