"""The learner's tables file (.npz): what a robot learned, so it must never be lost or destroyed.

- A path that cannot be used (a directory, a missing or read-only folder) is refused at start.
- A file that does not load (corrupt, truncated, another shape) is refused with one line, and never written
  over afterwards.
- Saves are atomic: a temporary file in the same folder, fsync, rename, so a crash or a full disk leaves the
  previous file whole (the next start removes a temporary file a kill left). A failed save is one logged
  line, not a traceback.

Keys: `global_q`, `global_f` ((1, S, A)), and, since resumption, `episode` and the present teachers'
`teacher_ids`, `teacher_q`, `teacher_f` ((n, 1, S, A)) and `teacher_feedback_count`, so that a learner
killed and started again resumes with them. Files with only the global tables still load."""
import glob
import os
import zipfile

import numpy as np

from mtaps_ros.nodes.runtime import BadInput


class TablesFile:
    def __init__(self, path, source):
        self.path, self.source = path, source
        self.usable = False             # set once the file loaded, or was absent: only then is it written
        if not path:
            return
        if not path.endswith(".npz"):
            raise BadInput(f"{source}: tables_file: {path!r} must end in .npz")
        folder = os.path.dirname(os.path.abspath(path))
        if os.path.isdir(path):
            raise BadInput(f"{source}: tables_file: {path!r} is a directory")
        if not os.path.isdir(folder):
            raise BadInput(f"{source}: tables_file: the folder {folder!r} does not exist")
        if not os.access(folder, os.W_OK | os.X_OK) or (os.path.exists(path) and not os.access(path, os.R_OK)):
            raise BadInput(f"{source}: tables_file: cannot write in {folder!r} (read-only or no permission)")

    def load(self, shape):
        """The saved arrays ({} when there is no file); BadInput naming the file when it cannot be used."""
        if not self.path:
            return {}
        for stale in glob.glob(glob.escape(self.path) + ".*.partial"):     # a learner killed while saving
            os.unlink(stale)
        if not os.path.exists(self.path):
            self.usable = True
            return {}
        try:
            with np.load(self.path, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
            raise BadInput(f"{self.source}: tables_file: {self.path}: not a learner tables file "
                           f"({type(error).__name__}: {error}); it is left as it is") from None
        for key in ("global_q", "global_f"):
            if key not in arrays:
                raise BadInput(f"{self.source}: tables_file: {self.path}: no {key}; it is left as it is")
            if arrays[key].shape != shape:
                raise BadInput(f"{self.source}: tables_file: {self.path}: {key} has shape {arrays[key].shape}, "
                               f"this map needs {shape}; it is left as it is")
        teachers = arrays.get("teacher_ids", np.array([])).shape
        expected = {"teacher_q": teachers + shape, "teacher_f": teachers + shape,
                    "teacher_feedback_count": teachers + shape[:1]}
        for key, want in expected.items():
            if teachers[0] and (key not in arrays or arrays[key].shape != want):
                raise BadInput(f"{self.source}: tables_file: {self.path}: {key} does not fit its "
                               f"{teachers[0]} teachers' tables of shape {shape}; it is left as it is")
        self.usable = True
        return arrays

    def save(self, arrays):
        """Write atomically; returns '' or the reason it failed (the previous file is then untouched)."""
        if not self.path or not self.usable:
            return ""
        partial = f"{self.path}.{os.getpid()}.partial"
        try:
            with open(partial, "wb") as handle:
                np.savez(handle, **arrays)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(partial, self.path)
            folder = os.open(os.path.dirname(os.path.abspath(self.path)), os.O_RDONLY)
            try:
                os.fsync(folder)
            finally:
                os.close(folder)
            return ""
        except OSError as error:
            try:
                os.unlink(partial)
            except OSError:
                pass
            return f"could not save {self.path}: {error.strerror or error}"
