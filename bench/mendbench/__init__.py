"""mendbench: the completion benchmark of Mend against ground truth.

Modules: :mod:`mesh` (OBJ reader, procedural surfaces, unit-box scaling, normals),
:mod:`holes` (geodesic hole cutting), :mod:`metrics` (exact point-to-triangle accuracy,
coverage, density, detail ratio, input integrity), :mod:`methods` (the completions compared),
:mod:`runner` (cases, isolation, JSON/markdown), :mod:`render` (headless PNG pictures),
:mod:`targets` (the detail synthesis issue's targets judged per model).
"""
