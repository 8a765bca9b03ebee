from pc_from_image.cli.app import main

main()
