"""Entry point of the ``sus`` command: dispatches to one module per verb.

Each verb module has a one-line docstring (its help), ``add_arguments(parser)`` and
``main(args) -> int``. User mistakes end as one line on stderr and exit status 2.
"""

import argparse
import importlib
import signal
import sys

import sus
from sus import __version__

# The verbs that join a ROS domain: a ROS_DOMAIN_ID in the environment that is no domain id
# is one line of theirs, not the DDS errors of each process they start.
ROS_VERBS = ('record', 'play', 'replay-test', 'up', 'switch', 'bench')
VERBS = ('paper', 'laws', 'simulate', 'record', 'play', 'replay-test', 'analyze', 'bag', 'up',
         'switch', 'bench', 'sweep')


def build_parser(verbs=VERBS):
    """The parser of ``sus`` with the subcommands ``verbs`` (each one's module imported)."""
    parser = argparse.ArgumentParser(prog='sus', description=sus.__doc__.strip())
    parser.add_argument('--version', action='version', version=f'sus {__version__}')
    subparsers = parser.add_subparsers(dest='verb', metavar='VERB', required=True)
    for name in verbs:
        module = importlib.import_module(f'sus.cli.{name.replace("-", "_")}')
        help_text = module.__doc__.strip().splitlines()[0]
        verb = subparsers.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(verb)
        verb.set_defaults(run=module.main)
    return parser


def user_errors():
    """The errors that are a user's mistake, told in one line."""
    from sus.config import ConfigError
    from sus.domain import DomainUnavailable
    from sus.paper import NodeRunFailed
    from sus_plant import ParameterError
    return ConfigError, ParameterError, FileNotFoundError, NodeRunFailed, DomainUnavailable


def main(argv=None):
    try:
        return _dispatch(sys.argv[1:] if argv is None else argv)
    except KeyboardInterrupt:
        return 130


def _dispatch(argv):
    # Only the verb asked for is imported: some verbs talk to a running node set, on a
    # machine whose real-time nodes leave an ordinary process little CPU.
    verb = next((word for word in argv if not word.startswith('-')), None)
    if verb == 'up':
        # sus up notes SIGINT and SIGTERM from its first moment, whatever their inherited
        # disposition (a background job of a non-interactive shell starts with SIGINT
        # ignored): a stop before its run began is said in one line, exit 130 (sus.cli.up).
        # Noted, never raised, the imports are not cut short.
        from sus.nodes.stopping import note_signals
        note_signals()
        return _run_verb(build_parser([verb]), argv)
    # While the verb's modules are imported (numpy, rclpy: most of a second), a Ctrl-C ends
    # sus at once and without a word: raised inside a C extension's import, the
    # KeyboardInterrupt would surface as an ImportError's traceback.
    quiet = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    if quiet:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
    parser = build_parser([verb] if verb in VERBS else VERBS)
    if quiet:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    return _run_verb(parser, argv)


def _run_verb(parser, argv):
    args = parser.parse_args(argv)
    if args.verb in ROS_VERBS and getattr(args, 'domain_id', None) is None:
        from sus.cli.arguments import environment_domain_id
        try:
            environment_domain_id()
        except argparse.ArgumentTypeError as error:
            print(f'sus {args.verb}: error: {error}', file=sys.stderr)
            return 2
    try:
        return args.run(args)
    except Exception as error:
        if not isinstance(error, user_errors()):
            raise
        print(f'sus {args.verb}: error: {error}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
