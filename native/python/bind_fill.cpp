#include "bindings.h"

namespace mend::python {

void bind_fill(py::module_& module) { (void)module; }

}  // namespace mend::python
