"""A secured run: the throwaway CA and certificates (`pki`), Mosquitto's TLS listener,
passwords and ACL (`mosquitto`), every file of one run (`files`) and how `companion sil
--secure` applies them to the stack (`stack`)."""
