#!/usr/bin/env python3
"""A studio's own asset checker, built on USD's validation framework alone, that runs furpipe's
rules beside USD's (and the studio's) through furpipe's UsdValidation plugin.

It imports only pxr. USD finds furpipe's validators from the plugin folder, and imports
furpipe to run them the first time they are needed. Run it as:

    PXR_PLUGINPATH_NAME="$(furpipe plugin-path)" python ci/studio_checker.py ASSET.usda [...]

It prints each error as `file: validator: message` and exits 1 if there is one, 0 if not.
It needs usd-core 26.05 or later: older releases cannot load validators written in Python.
"""
import sys

from pxr import Usd, UsdValidation


def check(paths: list[str]) -> int:
    registry = UsdValidation.ValidationRegistry()
    context = UsdValidation.ValidationContext(registry.GetOrLoadAllValidators())
    failed = 0
    for path in paths:
        stage = Usd.Stage.Open(path)
        for error in context.Validate(stage):
            if error.GetType() == UsdValidation.ValidationErrorType.Error:
                failed += 1
                name = error.GetValidator().GetMetadata().name if error.GetValidator() else error.GetName()
                print(f"{path}: {name}: {error.GetMessage()}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(check(sys.argv[1:]))
