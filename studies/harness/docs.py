"""The first sentence of a study's docstring, read from its source without importing it
(``python -m studies --list`` stays fast and works while a study is being written)."""
import ast
import importlib.util
import pathlib

_ABBREVIATIONS = ("fig", "figs", "eq", "eqs", "e.g", "i.e", "vs", "cf", "ref", "refs", "no", "approx", "sec", "st")  # "St. Venant"


def first_sentence(doc: str) -> str:
    """The first sentence of a docstring's first paragraph (its lines joined), not a cut line."""
    para = " ".join((doc or "").strip().split("\n\n")[0].split())
    k = 0
    while True:
        k = para.find(".", k)
        if k < 0:
            return para
        rest = para[k + 1:]
        word = para[:k].rsplit(" ", 1)[-1].lower()
        if (not rest or (rest[0] == " " and rest[1:2][:1].isupper())) and word not in _ABBREVIATIONS:
            return para[:k + 1]
        k += 1


def module_docstring(module_name: str) -> str:
    """The docstring of a module, read from its source without importing it."""
    try:
        spec = importlib.util.find_spec(module_name)
    except ModuleNotFoundError:
        spec = None
    if spec is None or not spec.origin or not pathlib.Path(spec.origin).is_file():
        return ""
    return ast.get_docstring(ast.parse(pathlib.Path(spec.origin).read_text())) or ""
