// The compiled extension `wamsep._core` of the package wamsep (python/wamsep/__init__.py re-exports
// it): the library's metric, sweeps and bases on numpy arrays and dump
// files, with the CLI's numbers bit for bit (README.md, "Python binding").
#include "binding.hpp"

#include <fmt/format.h>

#include "wamsep/version.hpp"

PYBIND11_MODULE(_core, m) {
  namespace py = pybind11;
  m.doc() =
      "Separability of perturbations in activation dumps of robot World Action Models: the C++ library of\n"
      "wam-separability on numpy arrays and dump files, with the CLI's numbers bit for bit.\n\n"
      "separability(pos, neg, pairs=None, **options)   the metric of one task at one (layer, timestep)\n"
      "sweep(paths, ...)                               `wam-separability separability`\n"
      "pairwise(paths, ...)                            `wam-separability pairwise`\n"
      "basis(rows=None, *, pos=None, neg=None, ...)    one steering subspace basis\n"
      "basis_sweep(paths, ...)                         `wam-separability basis`\n"
      "benjamini_hochberg(p)                           q-values\n\n"
      "Errors: ValueError for a bad argument or option value (the CLI's exit 2), wamsep.InputError (an OSError)\n"
      "for a bad input file (exit 1), each with the library's one-line message.";
  m.attr("__version__") = wam::kVersion;

  // wam::InputError: a problem with an input file (the CLI's exit 1). wam::ParameterError: a bad
  // option value (the CLI's exit 2), a ValueError here, named by the binding's keyword.
  static py::exception<wam::InputError> input_error(m, "InputError", PyExc_OSError);
  py::register_exception_translator([](std::exception_ptr error) {
    try {
      if (error) std::rethrow_exception(error);
    } catch (const wam::ParameterError& e) {
      PyErr_SetString(PyExc_ValueError, fmt::format("{}: {}", wamsep::keyword_of(e.parameter()), e.detail()).c_str());
    } catch (const wam::InputError& e) {
      input_error(e.what());
    }
  });

  wamsep::add_metric_bindings(m);
  wamsep::add_sweep_bindings(m);
  wamsep::add_basis_bindings(m);
}
