#include "bindings.h"

namespace mend::python {

void bind_io(py::module_& module) { (void)module; }

}  // namespace mend::python
