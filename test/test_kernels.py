"""Every compiled kernel of the package is built one way, read from the sources with ast:
cached on disk, and with numpy's error model, whose divisions carry no zero check (that
check keeps each array's reference count alive across the kernel; docs/model.md)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('sus', 'sus_plant', 'sus_controller', 'sus_road')


def kernel_decorators():
    """[(path:line, decorator)] of every njit decorator in the package's sources."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob('*.py')):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.FunctionDef):
                    found += [(f'{path.relative_to(ROOT)}:{node.lineno}', decorator)
                              for decorator in node.decorator_list
                              if 'njit' in ast.unparse(decorator)]
    return found


def test_every_kernel_is_cached_and_compiled_with_numpys_error_model():
    decorators = kernel_decorators()
    assert len(decorators) >= 25   # the sources are read: the kernels of every part

    def options(decorator):
        if not isinstance(decorator, ast.Call):
            return {}
        return {keyword.arg: ast.literal_eval(keyword.value) for keyword in decorator.keywords}

    built_otherwise = [where for where, decorator in decorators
                       if not {'cache': True, 'error_model': 'numpy'}.items()
                       <= options(decorator).items()]
    assert built_otherwise == []
