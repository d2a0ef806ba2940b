#include "bindings.h"

namespace mend::python {

void bind_holes(py::module_& module) { (void)module; }

}  // namespace mend::python
