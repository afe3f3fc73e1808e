"""The architecture, read from the sources with ast (nothing is imported): the direction of
the imports (the core stays plain Python and numpy under everything else, only the CLI
imports the CLI, neither the package nor the tests lean on the benchmarks; every import
counts, those inside functions too), and how every compiled kernel is built.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('sus', 'sus_plant', 'sus_controller', 'sus_road')
ROS = ('rclpy', 'builtin_interfaces', 'rcl_interfaces', 'rosgraph_msgs')

# The rclpy-free core, and what of the project each part of it may import besides itself.
# Only core parts may be named there, so nothing reaches rclpy (or sus.nodes) the long way
# round. A new rclpy-free module goes here.
CORE = {
    'sus_plant': (),
    'sus_controller': ('sus_plant',),
    'sus_road': ('sus_plant',),
    'sus.metrics': ('sus_plant', 'sus_controller', 'sus_road'),
    'sus.params_yaml': (),
    'sus.text_file': (),
    'sus.config': ('sus_plant', 'sus_controller', 'sus_road', 'sus.params_yaml',
                   'sus.text_file'),
    'sus.simulation': ('sus_plant', 'sus_controller'),
    'sus.topics': ('sus_plant',),
    'sus.diagnostics': ('sus.topics',),
    'sus.cdr': ('sus.topics',),
    'sus.node_parameters': ('sus_plant', 'sus_controller', 'sus_road'),
    'sus.nodes.arbiter': ('sus_plant', 'sus.topics'),
    'sus.html': (),
    'sus.domain': (),
    'sus.run_control': (),
    'sus.with_parent': (),
    'sus.fast_dds': ('sus.config',),
    'sus.nodes.realtime': (),
    'sus.delay_line': ('sus.nodes.realtime',),
    'sus.netns': (),
    'sus.plots': ('sus_plant',),
    'sus.batch': ('sus_plant', 'sus_controller', 'sus.metrics', 'sus.simulation'),
    'sus.bag': ('sus_plant', 'sus_controller', 'sus_road', 'sus.config', 'sus.metrics',
                'sus.simulation', 'sus.topics', 'sus.diagnostics', 'sus.html', 'sus.plots',
                'sus.text_file'),
    'sus.study': ('sus_plant', 'sus_controller', 'sus_road', 'sus.config', 'sus.metrics',
                  'sus.simulation', 'sus.batch', 'sus.bag', 'sus.html', 'sus.plots'),
}
# The sus package itself holds only its version: any part may import that.
PACKAGE_ROOT = ('sus', 'sus.__version__')


def files(part):
    """The source files of ``part`` (a dotted package or module name)."""
    path = ROOT.joinpath(*part.split('.'))
    if path.is_dir():
        return sorted(path.rglob('*.py'))
    assert path.with_suffix('.py').is_file(), f'{part} is listed but has no source'
    return [path.with_suffix('.py')]


def module_name(path):
    parts = path.relative_to(ROOT).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def imports(path):
    """[(line, module)] of every import in ``path``; ``from a import b`` gives a and a.b (b
    may be a module), relative imports resolved."""
    package = module_name(path).split('.')
    if path.name != '__init__.py':
        package = package[:-1]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                base = '.'.join(package[:len(package) - node.level + 1] + ([base] if base else []))
            found.append((node.lineno, base))
            found += [(node.lineno, f'{base}.{alias.name}') for alias in node.names]
    return found


def within(module, part):
    return module == part or module.startswith(part + '.')


def is_ros(module):
    top = module.split('.')[0]
    return top in ROS or top.endswith('_msgs')


def violations(paths, forbidden):
    return [f'{path.relative_to(ROOT)}:{line} imports {module}'
            for path in paths for line, module in imports(path) if forbidden(module)]


def package_files():
    return [path for package in PACKAGES for path in sorted((ROOT / package).rglob('*.py'))]


def test_the_core_names_only_core_parts():
    for part, allowed in CORE.items():
        assert set(allowed) <= set(CORE), f'{part} may import {set(allowed) - set(CORE)}'


@pytest.mark.parametrize('part', CORE)
def test_the_core_imports_no_ros_and_nothing_above_it(part):
    """No rclpy, message package or sus.nodes module; of the project only itself and the
    core parts listed for it."""
    def forbidden(module):
        first_party = module.split('.')[0] in PACKAGES
        return is_ros(module) or first_party and module not in PACKAGE_ROOT and not any(
            within(module, allowed) for allowed in (part, *CORE[part]))

    assert violations(files(part), forbidden) == []


def test_only_the_cli_imports_the_cli():
    """sus.cli is the top: the nodes, the bag tools, the bench build on nothing of it."""
    outside = [path for path in package_files() if not within(module_name(path), 'sus.cli')]
    assert violations(outside, lambda module: within(module, 'sus.cli')) == []


def test_neither_the_package_nor_the_tests_import_the_benchmarks_or_the_test_harness():
    benchmarks = {'benchmarks', *(path.stem for path in (ROOT / 'benchmarks').glob('*.py'))}
    harness = {path.stem for path in (ROOT / 'test').glob('*.py')} | {'test', 'acme_ride'}
    tests = sorted((ROOT / 'test').rglob('*.py'))
    assert violations(package_files(), lambda module: module.split('.')[0] in
                      benchmarks | harness) == []
    assert violations(tests, lambda module: module.split('.')[0] in benchmarks) == []


def test_every_kernel_is_cached_and_compiled_with_numpys_error_model():
    # numpy's error model: its divisions carry no zero check, which keeps each array's
    # reference count alive across the kernel (docs/model.md).
    decorators = [(f'{path.relative_to(ROOT)}:{node.lineno}', decorator)
                  for path in package_files()
                  for node in ast.walk(ast.parse(path.read_text(), str(path)))
                  if isinstance(node, ast.FunctionDef)
                  for decorator in node.decorator_list if 'njit' in ast.unparse(decorator)]
    assert len(decorators) >= 25   # the sources are read: the kernels of every part

    def options(decorator):
        if not isinstance(decorator, ast.Call):
            return {}
        return {keyword.arg: ast.literal_eval(keyword.value) for keyword in decorator.keywords}

    built_otherwise = [where for where, decorator in decorators
                       if not {'cache': True, 'error_model': 'numpy'}.items()
                       <= options(decorator).items()]
    assert built_otherwise == []
