# The version of the project, written here only: CMakeLists.txt reads it (the CLI, the C++ headers'
# wamsep/version.hpp and the compiled extension report it; test_package checks that they agree) and
# so does pyproject.toml. Keep it one line __version__ = "X.Y.Z".
__version__ = "0.1.0"
