from dualarm.cli import main

main()
