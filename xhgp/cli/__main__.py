from xhgp.cli import run

run()
