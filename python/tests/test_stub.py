# SPDX-License-Identifier: Apache-2.0
"""python/takens/_takens.pyi against the built module: the same public names; for each function,
method and constructor the same parameters in the same order, the same keyword-only marker and a
default exactly where the module has one; properties where the module has properties."""
import ast
import inspect
import pathlib

import takens
from takens import _takens

STUB = ast.parse((pathlib.Path(__file__).resolve().parents[1] / "takens" / "_takens.pyi")
                 .read_text())


def runtime_signature(obj):
    """(names, keyword-only names, names with a default) from pybind11's docstring signature."""
    first = obj.__doc__.splitlines()[0]
    head, _, _ = first.partition(" -> ")
    tree = ast.parse(f"def {head}: pass").body[0].args
    return signature_of(tree)


def signature_of(args):
    names = [a.arg for a in args.args]
    kwonly = [a.arg for a in args.kwonlyargs]
    defaults = names[len(names) - len(args.defaults):] if args.defaults else []
    defaults += [a.arg for a, d in zip(args.kwonlyargs, args.kw_defaults) if d is not None]
    return names + kwonly, kwonly, sorted(defaults)


def stub_defs(body):
    return {n.name: n for n in body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}


def stub_constants(body):
    return {n.target.id: n.annotation.id for n in body if isinstance(n, ast.AnnAssign)}


def public(names):
    return {n for n in names if not n.startswith("_")}


def test_the_stub_names_what_the_module_has():
    defs, constants = stub_defs(STUB.body), stub_constants(STUB.body)
    assert public(dir(_takens)) | {"__version__"} == public(defs) | public(constants) | \
        {"__version__"}
    assert "__version__" in constants
    for name, type_name in constants.items():
        assert type(getattr(_takens, name)).__name__ == type_name, name
    assert set(takens.__all__) == public(dir(_takens)) | {"__version__"}


def test_functions_and_methods_have_the_stubs_parameters():
    checked = 0
    for name, node in stub_defs(STUB.body).items():
        obj = getattr(_takens, name)
        if isinstance(node, ast.FunctionDef):
            assert runtime_signature(obj) == signature_of(node.args), name
            checked += 1
            continue
        members = stub_defs(node.body)
        runtime = {k for k, v in vars(obj).items() if not k.startswith("_")}
        assert runtime == public(members), name
        for member, sub in members.items():
            value = inspect.getattr_static(obj, member)
            is_property = any(isinstance(d, ast.Name) and d.id == "property"
                              for d in sub.decorator_list)
            assert isinstance(value, property) == is_property, f"{name}.{member}"
            if not is_property:
                # pybind11 writes `self: takens._takens.Class` first; the stub writes `self`.
                assert runtime_signature(getattr(obj, member)) == signature_of(sub.args), \
                    f"{name}.{member}"
            checked += 1
    assert checked >= 25
