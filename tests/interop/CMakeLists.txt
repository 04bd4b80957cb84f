pdma_add_test(interop_tests SOURCES test_onnx.cpp LIBS pdma::interop pdma::infer onnx_proto protobuf::libprotobuf)
