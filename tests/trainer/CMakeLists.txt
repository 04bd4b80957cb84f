pdma_add_test(trainer_tests SOURCES test_gradients.cpp test_trainer.cpp LIBS pdma::trainer)
