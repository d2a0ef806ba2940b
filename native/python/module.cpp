// mend._native: the compiled core. Each area binds itself in its own bind_<area>.cpp.
#include "bindings.h"

PYBIND11_MODULE(_native, module) {
    module.doc() = "Mend's compiled core: point-cloud I/O, neighbourhoods, normals, hole detection.";
    mend::python::bind_core(module);
    mend::python::bind_options(module);
    mend::python::bind_io(module);
    mend::python::bind_geometry(module);
    mend::python::bind_holes(module);
    mend::python::bind_fill(module);
    mend::python::bind_mesh(module);
}
