"""The ground every layer of the workbench stands on; it imports nothing of the project.

* :mod:`safeio.errors`: the errors every rejected input or failed run raises, and the one-line
  form the command line prints;
* :mod:`safeio.description`: the base of the validated description models (frozen, strict in
  type, no unknown keys, no NaN or infinity) and the pydantic-to-ConfigError translation;
* :mod:`safeio.files`: reads of regular files only, within a stated size, and atomic writes (a
  reader sees the old file or the new one, never a part);
* :mod:`safeio.npz`: ``.npz`` files read within bounds checked on their declared shapes;
* :mod:`safeio.manifest`, :mod:`safeio.output_folder`: the rule of every output folder (the
  workbench replaces only the files its manifest lists).
"""
