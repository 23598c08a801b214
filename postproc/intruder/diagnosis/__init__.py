"""Mismatch diagnosis: a load-cell recording against the model (intruder-diagnose)."""
from __future__ import annotations

import ast
import hashlib
from functools import lru_cache
from pathlib import Path


def _code(tree: ast.AST) -> str:
    """The module's code without its docstrings (the comments are not in the tree)."""
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (
            isinstance(body, list)
            and body
            and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)
        ):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree, include_attributes=False)


@lru_cache(maxsize=None)
def method_hash(folder: Path | None = None) -> str:
    """The identity of the diagnosis's method: a hash of this package's code, its docstrings
    and comments left out, so that a wording change keeps it and any change of what the code
    does gives a new one. Each diagnosis records it (``method_hash``) and each proof the hashes
    of the diagnoses it counts: a result made by another method is told from the present
    one's."""
    h = hashlib.sha256()
    for f in sorted((folder or Path(__file__).resolve().parent).glob("*.py")):
        h.update(f.name.encode())
        h.update(_code(ast.parse(f.read_text(), str(f))).encode())
    return h.hexdigest()[:12]
