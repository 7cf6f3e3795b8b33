"""``nibble-drake vehicle show|check``: the resolved parameter set, and file checks."""

from nibble_drake.commands.common import add_json, add_vehicle, path_type
from nibble_drake.vehicle import dump_vehicle, load_vehicle, vehicle_to_dict


def _show(args):
    vehicle = load_vehicle(args.vehicle)
    return vehicle_to_dict(vehicle), dump_vehicle(vehicle).rstrip()


def _check(args):
    import yaml

    from nibble_drake.errors import InputError

    vehicle = load_vehicle(args.path)  # unreadable files and bad keys first, naming them
    with open(args.path) as fh:
        if yaml.safe_load(fh) is None:
            raise InputError(f"{args.path}: empty vehicle file (nothing to check; a vehicle "
                             "file holds sections such as steering: or tire:)")
    result = {"path": args.path, "ok": True, "name": vehicle.name}
    return result, f"{args.path}: ok ({vehicle.name})"


def register(sub):
    """Add the ``vehicle`` command family."""
    p = sub.add_parser("vehicle", help="show or check vehicle parameter files",
                       description="Show the resolved vehicle parameters (SI) or check a "
                                   "vehicle file. Files merge over the built-in 2004 F-150.")
    vsub = p.add_subparsers(dest="vehicle_command", metavar="ACTION",
                            parser_class=type(p))
    vsub.required = True
    show = vsub.add_parser("show", help="print the resolved parameter set in SI units",
                           description="Print the resolved parameter set in SI units "
                                       "(the built-in F-150, or --vehicle merged over it).")
    add_vehicle(show)
    add_json(show)
    show.set_defaults(handler=_show)
    check = vsub.add_parser("check", help="validate a vehicle file",
                            description="Validate a vehicle file: unknown keys, types, "
                                        "finite and positive values, consistent geometry. "
                                        "Exit 0 when valid, 2 with one line naming the key "
                                        "otherwise.")
    check.add_argument("path", metavar="PATH", type=path_type("PATH"),
                       help="vehicle YAML file")
    add_json(check)
    check.set_defaults(handler=_check)
