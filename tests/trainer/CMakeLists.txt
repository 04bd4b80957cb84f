pdma_add_test(trainer_tests SOURCES test_augment.cpp test_gradients.cpp test_trainer.cpp LIBS pdma::trainer)
pdma_add_test(trainer_cli_tests SOURCES test_cli.cpp LIBS pdma::trainer pdma::datafile)
pdma_add_test(trainer_resume_tests SOURCES test_resume.cpp LIBS pdma::trainer pdma::datafile)
