#!/usr/bin/env python3
"""Print the RIHS01 type hash of each .msg file this crate defines or vendors without one.

The hashes are computed by ROS 2's own code, the steps a colcon build of the package runs:
rosidl_adapter turns each .msg into .idl, and rosidl_generator_type_description parses that,
joins the type descriptions of the dependencies (read from their installed .json files) and
hashes the result. Neither px4_msgs nor eots_msgs is installed, so their hashes come from here;
paste them into the Rust TYPE_HASH constants.

Before printing, the same pipeline recomputes the hash of every vendored standard .msg in
msgs/definitions/ (std_msgs/Header, sensor_msgs/JointState, ...) and checks it against the
hash_string the ROS install ships: a mismatch means the tooling or a vendored file is wrong.

Run it with a Python that has rosidl_adapter, rosidl_parser and
rosidl_generator_type_description, e.g.

    /work/rosvenv/bin/python msgs/tools/type_hashes.py [--share /opt/ros/jazzy/share]

Exit status 1 when a check fails.
"""

import argparse
import contextlib
import io
import json
from pathlib import Path
import sys
import tempfile

from rosidl_adapter.msg import convert_msg_to_idl
from rosidl_generator_type_description import generate_type_hash

CRATE = Path(__file__).resolve().parent.parent

# (package, directory holding msg/*.msg) of the packages whose hashes we need.
OWN = [
    ('eots_msgs', CRATE),
    ('px4_msgs', CRATE / 'definitions' / 'px4_msgs'),
]


def describe(package, package_dir, share):
    """Run .msg -> .idl -> type description for every msg/*.msg of one package.

    Returns {type name: generated JSON (type_description_msg and type_hashes)}.
    """
    package_dir = package_dir.resolve()
    msg_files = sorted(p.relative_to(package_dir) for p in package_dir.glob('msg/*.msg'))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        idl_dir = tmp / 'idl'
        idl_tuples = []
        # The adapter reports every file it reads and writes on stdout; keep stdout for hashes.
        with contextlib.redirect_stdout(io.StringIO()):
            for msg_file in msg_files:
                convert_msg_to_idl(package_dir, package, msg_file, idl_dir / 'msg')
                idl_tuples.append(f'{idl_dir}:msg/{msg_file.stem}.idl')
        # Dependencies are looked up as <share>/<pkg>/msg/<Type>.json, as in a colcon build.
        include_paths = [
            f'{d.name}:{d}' for d in sorted(share.iterdir())
            if (d / 'msg').is_dir() and d.name != package
        ]
        arguments = tmp / 'arguments.json'
        arguments.write_text(json.dumps({
            'package_name': package,
            'output_dir': str(tmp / 'out'),
            'idl_tuples': idl_tuples,
            'include_paths': include_paths,
        }))
        out = {}
        for json_file in generate_type_hash(str(arguments)):
            generated = json.loads(Path(json_file).read_text())
            out[top_level(generated)[0]] = generated
        return out


def top_level(generated):
    """(type name, hash) of the type a generated .json file is about, not of a dependency."""
    name = generated['type_description_msg']['type_description']['type_name']
    first = generated['type_hashes'][0]
    assert first['type_name'] == name, f'{first["type_name"]} listed before {name}'
    return name, first['hash_string']


def check_vendored(share):
    """Recompute every vendored standard type and compare with what the ROS install ships."""
    ok = True
    for package_dir in sorted((CRATE / 'definitions').iterdir()):
        package = package_dir.name
        if not (share / package).is_dir():
            continue  # not a package of this ROS install (px4_msgs)
        for name, generated in describe(package, package_dir, share).items():
            shipped_file = share / package / 'msg' / (name.rsplit('/', 1)[1] + '.json')
            shipped = json.loads(shipped_file.read_text())
            ours, theirs = top_level(generated)[1], top_level(shipped)[1]
            same = (
                ours == theirs and
                generated['type_description_msg'] == shipped['type_description_msg']
            )
            msg_file = package_dir / 'msg' / shipped_file.with_suffix('.msg').name
            text_note = ''
            if msg_file.read_bytes() != shipped_file.with_suffix('.msg').read_bytes():
                text_note = ' (vendored .msg text differs from the installed one)'
            print(f'{"ok  " if same else "FAIL"} {name} {ours}{text_note}', file=sys.stderr)
            ok = ok and same
    return ok


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument(
        '--share', type=Path, default=Path(sys.prefix) / 'share',
        help='share/ directory of a ROS 2 install holding <pkg>/msg/<Type>.json '
             '(default: %(default)s)')
    args = parser.parse_args()

    if not check_vendored(args.share):
        print('recomputed hashes of standard types do not match the shipped ones',
              file=sys.stderr)
        return 1
    for package, package_dir in OWN:
        for name, generated in sorted(describe(package, package_dir, args.share).items()):
            print(*top_level(generated))
    return 0


if __name__ == '__main__':
    sys.exit(main())
