from gfstool.cli.main import run

run()
